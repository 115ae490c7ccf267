"""What the scripted agent is configured with (an ablation is a configuration) and what it reports:
each subtask's outcome (attempts, handoff, routing, prerequisites) and the episode's."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any


@dataclass(frozen=True)
class AgentConfig:
    use_understanding: bool = True  # the routing checks: semantic, visual, input quality, pose uncertainty
    use_scene_understanding: bool = True  # describe_scene: grounding, prerequisites, the end-of-plan check
    use_bridge: bool = True
    use_evolution: bool = True
    only_policy: str | None = None  # single-policy ablation: every subtask to this policy
    retries_per_policy: int = 1
    max_steps: int = 400
    failures_before_evolution: int = 2
    # paired seeds each proposed evolution is validated on: dev-split seeds (below 1000), never the test
    # seeds an evaluation scores, and away from the low dev seeds a dev evaluation starts at
    validation_seeds: tuple[int, ...] = (900, 901)
    grasp_steps: int = 3  # grasp-adaptation grid steps tried per direction
    verify_at_end: bool = True  # re-describe the scene after the plan and redo what a later rollout undid

    @staticmethod
    def ablation(name: str) -> AgentConfig:
        if name == "full":
            return AgentConfig()
        if name == "no_understanding":  # the paper's ablation: no tool of the understanding group at all
            return AgentConfig(use_understanding=False, use_scene_understanding=False)
        if name == "no_routing_checks":  # the scene is described; routing without the four checks
            return AgentConfig(use_understanding=False)
        if name == "no_bridge":
            return AgentConfig(use_bridge=False)
        if name == "no_evolution":
            return AgentConfig(use_evolution=False)
        if name.startswith("only:"):
            return AgentConfig(only_policy=name.split(":", 1)[1], use_bridge=False)
        raise ValueError(f"unknown ablation {name!r}: full, no_understanding, no_routing_checks, no_bridge, "
                         "no_evolution, only:<policy>")


@dataclass
class SubtaskOutcome:
    skill: str
    obj: str
    target: str | None
    instruction: str
    policy: str | None
    success: bool
    attempts: list[dict[str, Any]] = field(default_factory=list)
    bridge: dict[str, Any] | None = None
    routing: dict[str, Any] | None = None
    # subtasks done first because a policy said this one needs them (a drawer pushed shut over the object)
    prerequisites: list[dict[str, Any]] = field(default_factory=list)


@dataclass
class EpisodeReport:
    suite: str
    task: str
    seed: int
    instruction: str
    subtasks: list[SubtaskOutcome]
    success: bool | None = None
    progress: float | None = None
    error: str | None = None
    session_id: str | None = None
    artifacts: dict[str, str] = field(default_factory=dict)
    repairs: list[SubtaskOutcome] = field(default_factory=list)  # subtasks redone after the end-of-plan check
    # The simulator's final goal predicates ({predicate, satisfied}), read by the evaluation harness from
    # the in-process server after the agent is done: which one broke is what a failure analysis needs.
    # No tool reveals them, so the agent never sees them.
    final_predicates: list[dict[str, Any]] = field(default_factory=list)
    # LIBERO's own criterion, read the same way: the first step after which the whole goal held, whatever
    # the agent did after (LIBERO's protocol ends the episode there); ``success`` asks it to hold at the end.
    goal_first_held_at: int | None = None

    def to_dict(self) -> dict[str, Any]:
        return {
            "suite": self.suite, "task": self.task, "seed": self.seed, "instruction": self.instruction,
            "success": self.success, "progress": self.progress, "error": self.error,
            "session_id": self.session_id, "artifacts": self.artifacts,
            "subtasks": [s.__dict__ for s in self.subtasks], "repairs": [s.__dict__ for s in self.repairs],
            "final_predicates": self.final_predicates, "goal_first_held_at": self.goal_first_held_at,
        }


def last_mover(out: SubtaskOutcome, previous: str | None) -> str | None:
    """The policy that last moved the robot (the next one takes over from its state), else ``previous``."""
    movers = [a["policy"] for a in out.attempts if a.get("steps")]
    return movers[-1] if movers else previous
