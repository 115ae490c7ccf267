"""``TampPolicy``: plan symbolically from the perceived scene, then execute with motion primitives.

``check`` builds the PDDL problem from the observation's *perception* (never ground truth) and runs
the planner: an object outside the known set, a goal the domain cannot express (drawers, knobs),
or a goal with no plan (a closed drawer to put something in) raises OutOfCompetence with the
reason, before any action. ``reset`` plans the same way and prepares the grounded motion; ``act``
steps it and returns None when the plan has been executed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from core.errors import OutOfCompetence
from policies import primitives as P
from policies.port import Policy
from policies.tamp.grounding import PlanGrounder
from policies.tamp.knowledge import ObjectTable, evolved_object_table, load_object_table
from policies.tamp.planner import PlanStep, plan
from policies.tamp.problem import build_scene, goal_for, lifted, problem_pddl, table_zones
from sim.subtasks import Subtask
from sim.types import Observation


@dataclass(frozen=True)
class PlannedSubtask:
    subtask: Subtask
    problem: str
    plan: tuple[PlanStep, ...]
    # the goal held in the model but not in the simulator: the plan sets the object down again
    again: bool = False


class TampPolicy(Policy):
    """Task-and-motion planning over the known object set (policies/tamp/objects.yaml)."""

    name = "tamp"
    # A planned motion ends by itself (act -> None): when the goal holds mid-place, the runner lets it
    # release and retreat for up to this many steps, whatever a caller's shorter wrap-up for policies
    # that never stop. (A thin box's On holds while it is still 4-5 cm above the table: 60 steps left
    # lh10's popcorn in a closed hand, and TAMP's next plan started by "placing" it.)
    finish_steps = 200

    def __init__(self, objects_file: Path | str | None = None, table: ObjectTable | None = None,
                 clearance: P.Clearance | None = None):
        # The evolved table (shipped + added types + tuned grasp offsets) unless a caller fixes one.
        self.table = table or (load_object_table(objects_file) if objects_file else evolved_object_table())
        self.clearance = clearance or P.Clearance()
        self.planned: PlannedSubtask | None = None
        self._grounder: PlanGrounder | None = None
        self._exec: P.MotionExecutor | None = None
        self._scene_map: dict[str, np.ndarray] = {}

    def bind_scene_map(self, places: Mapping[str, Any]) -> None:
        """The scene's map of named places (``SimSession.region_positions``, what describe_scene gives
        the agent): TAMP uses the table's zones from it (\"the popcorn's initial region\") as place
        targets. Regions of objects and fixtures are not taken from it: those move, and TAMP derives
        them from the perceived poses."""
        self._scene_map = {n: np.asarray(p, float) for n, p in places.items()}

    def _zones(self, obs: Observation) -> dict[str, np.ndarray]:
        return table_zones(self._scene_map, obs.perception)

    def plan_for(self, subtask: Subtask, obs: Observation) -> PlannedSubtask:
        """The plan for a subtask in the perceived scene; OutOfCompetence with the reason if none."""
        self._check_workspace(obs)
        scene = build_scene(obs.perception, obs.articulation, obs.robot_state, self.table, self._zones(obs))
        goal = goal_for(subtask, scene)
        problem = problem_pddl(scene, goal)
        steps = tuple(plan(problem))
        again = False
        if not steps and (off := lifted(scene, goal)) is not None:
            # The runner asks a policy only while the simulator's predicate does not hold: a goal that holds
            # in the model holds there too coarsely (a bowl on the plate, 4 cm off its centre, which LIBERO's
            # On does not count). Pick it from where it is and set it down again as a placement would.
            problem = problem_pddl(off, goal)
            steps = tuple(plan(problem))
            again = bool(steps)
        if not steps:
            raise OutOfCompetence(
                f"nothing to plan: in the TAMP model of the perceived scene {subtask.predicate} already holds "
                "and the object cannot be picked to be set down again (what the simulator's check still misses "
                "is finer than its geometry)", details={"reason": "goal_holds_in_model"})
        return PlannedSubtask(subtask, problem, steps, again)

    def _check_workspace(self, obs: Observation) -> None:
        if not obs.perception:
            raise OutOfCompetence("TAMP needs perceived object poses and the observation has none",
                                  details={"reason": "no_perception"})

    def check(self, subtask: Subtask, obs: Observation) -> None:
        self.plan_for(subtask, obs)

    def reset(self, subtask: Subtask, obs: Observation) -> None:
        self.planned = self.plan_for(subtask, obs)
        self._grounder = PlanGrounder(self.planned.plan, self.table, self.clearance, self._zones(obs))
        ctx = P.MotionContext(obs)
        self._exec = P.MotionExecutor(ctx, self._grounder.motion(ctx))

    def act(self, obs: Observation) -> np.ndarray | None:
        if self._exec is None:
            raise RuntimeError("reset() the TAMP policy before act()")
        return self._exec.act(obs)

    @property
    def failure_reason(self) -> str | None:
        """Why execution stopped early (a missed grasp, an object no longer perceived), if it did."""
        return self._grounder.log.reason if self._grounder and self._grounder.log.failed_step else None

    @property
    def log(self) -> Sequence[str]:
        """The motion log of the plan being executed."""
        return self._exec.ctx.log if self._exec else ()

    def report(self) -> dict[str, object]:
        """The plan and what happened to each step, for the run's record."""
        return {
            "plan": [str(s) for s in self.planned.plan] if self.planned else [],
            "sets_down_again": bool(self.planned and self.planned.again),
            "events": list(self._grounder.log.events) if self._grounder else [],
            "failure_reason": self.failure_reason,
            "motion_log": list(self.log),
            "object_table_version": self.table.version,
        }
