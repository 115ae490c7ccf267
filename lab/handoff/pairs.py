"""The ordered policy pairs (A → B) that the ``roboharness_lh`` classes need, for the handoff benchmark.

Each pair is a scene (an lh class), the setup steps that bring the scene to the handoff — the last
one is A's subtask, earlier ones are stages of the same class that must be done first — and B's
subtask. Policies are the ones the agent routes to for those subtasks in ``sim/lh_suite.py``'s
classes: TAMP for precise pick-and-place over its object set, ``bc_articulated`` for drawers and
the stove knob, ``bc_pickplace`` for pick-and-place of objects outside TAMP's set.

A setup step that its policy fails on a seed is redone by the privileged scripted expert (which
exists to produce states, never to be measured); the benchmark records on which seeds that
happened, so a reader knows whose terminal state B started from.
"""

from __future__ import annotations

from dataclasses import dataclass

from core.errors import InvalidInput, NotFound
from sim.subtasks import Subtask

LH = "roboharness_lh"
_TOP = "wooden_cabinet_1_top_region"
_PAN = "chefmate_8_frypan_1"


@dataclass(frozen=True)
class SetupStep:
    policy: str
    subtask: Subtask
    max_steps: int = 400


@dataclass(frozen=True)
class HandoffPair:
    """B's subtask after ``setup`` (whose last step is A's subtask) in one task scene."""

    key: str
    suite: str
    task: str
    setup: tuple[SetupStep, ...]
    second: Subtask
    second_policy: str
    keep: tuple[str, ...] = ()  # predicates A achieved that B's start (the default servo home) must not undo
    max_steps: int = 400  # B's step budget

    def __post_init__(self) -> None:
        if not self.setup:
            raise InvalidInput(f"pair {self.key}: needs at least A's step", field="setup")
        if self.second_policy == "privileged_expert":
            raise InvalidInput("the measured (second) policy must be an agent-facing policy, not the privileged "
                               "expert", field="second_policy")

    @property
    def first(self) -> SetupStep:
        return self.setup[-1]

    @property
    def label(self) -> str:
        return (f"{self.key}: {self.first.policy}:{self.first.subtask.skill} -> "
                f"{self.second_policy}:{self.second.skill}")


_BOWL_ON_STOVE = Subtask("pick_place_on", "akita_black_bowl_1", "flat_stove_1_cook_region", "put the bowl on the stove")
_STOVE_ON = Subtask("turn_on", "flat_stove_1", None, "turn on the stove")
_OPEN_TOP = Subtask("open", _TOP, None, "open the top drawer of the cabinet")
_CLOSE_TOP = Subtask("close", _TOP, None, "close the top drawer of the cabinet")

LH_PAIRS: dict[str, HandoffPair] = {p.key: p for p in (
    # lh07: TAMP sets the bowl on the stove, then the learned policy turns the knob next to it.
    HandoffPair("lh07", LH, "lh07_stove_bowl_wine", (SetupStep("tamp", _BOWL_ON_STOVE),),
                _STOVE_ON, "bc_articulated", keep=("(On akita_black_bowl_1 flat_stove_1_cook_region)",),
                max_steps=300),  # its successes take 60-135 steps (debug runs); failures would burn 400
    # lh01: the learned policy opens the top drawer, then TAMP puts the middle bowl in it.
    HandoffPair("lh01", LH, "lh01_drawer_bowls", (SetupStep("bc_articulated", _OPEN_TOP),),
                Subtask("pick_place_in", "akita_black_bowl_3", _TOP, "put the middle bowl in the top drawer"),
                "tamp", keep=(f"(Open {_TOP})",)),
    # lh09: TAMP places both bowls, then bc_pickplace (TAMP has no ramekin model) places the ramekin.
    HandoffPair("lh09", LH, "lh09_side_center_bowls",
                (SetupStep("tamp", Subtask("pick_place_on", "akita_black_bowl_1", "wooden_cabinet_1_top_side",
                                           "put the side bowl on the cabinet")),
                 SetupStep("tamp", Subtask("pick_place_on", "akita_black_bowl_2", "plate_1",
                                           "put the center bowl on the plate"))),
                Subtask("pick_place_on", "glazed_rim_porcelain_ramekin_1", "flat_stove_1_cook_region",
                        "put the ramekin on the stove"), "bc_pickplace",
                keep=("(On akita_black_bowl_2 plate_1)",)),
    # lh05: TAMP puts the bowl in the open drawer, the learned policy closes it, then the ketchup.
    HandoffPair("lh05", LH, "lh05_drawer_ketchup",
                (SetupStep("tamp", Subtask("pick_place_in", "akita_black_bowl_1", _TOP,
                                           "put the bowl in the top drawer")),
                 SetupStep("bc_articulated", _CLOSE_TOP)),
                Subtask("pick_place_on", "ketchup_1", "plate_1", "put the ketchup on the plate"), "bc_pickplace",
                keep=(f"(Close {_TOP})",)),
    # lh02: bc_pickplace (TAMP has no butter/pudding/pan model) fills the pan, the learned policy turns
    # the stove on, then bc_pickplace is asked to put the pan on the stove. B here is a subtask with no
    # demonstrations (lab/train/recipes.py LH_NO_EXPERT: the expert cannot grasp the pan), so this
    # pair measures whether B can do it at all from any start, not what the bridge adds. Measured
    # (Dec 14): the handoff itself is rarely reached — bc_pickplace failed the butter on every seed, and
    # the expert, which aims at the pan's centre, mostly failed the second item (it lands on the first):
    # 3 of 20 evaluation seeds and 0 of 18 memory seeds got through the setup.
    HandoffPair("lh02", LH, "lh02_pan_stove",
                (SetupStep("bc_pickplace", Subtask("pick_place_on", "butter_1", _PAN, "put the butter in the pan")),
                 SetupStep("bc_pickplace", Subtask("pick_place_on", "chocolate_pudding_1", _PAN,
                                                   "put the chocolate pudding in the pan")),
                 SetupStep("bc_articulated", _STOVE_ON)),
                Subtask("pick_place_on", _PAN, "flat_stove_1_cook_region", "put the frying pan on the stove"),
                "bc_pickplace", keep=("(TurnOn flat_stove_1)",)),
    # lh05b: lh05's first handoff: TAMP puts the bowl in the (initially open) top drawer, then the
    # learned policy closes the drawer with the bowl inside.
    HandoffPair("lh05b", LH, "lh05_drawer_ketchup",
                (SetupStep("tamp", Subtask("pick_place_in", "akita_black_bowl_1", _TOP,
                                           "put the bowl in the top drawer")),),
                _CLOSE_TOP, "bc_articulated", keep=(f"(In akita_black_bowl_1 {_TOP})",)),
)}

# Session 1's pair on libero_goal (kept for comparison; the privileged expert stands in for A).
LEGACY_PAIR = HandoffPair("goal_drawer", "libero_goal", "open_the_top_drawer_and_put_the_bowl_inside",
                          (SetupStep("privileged_expert", _OPEN_TOP),),
                          Subtask("pick_place_in", "akita_black_bowl_1", _TOP,
                                  "put the black bowl in the top drawer of the cabinet"), "tamp",
                          keep=(f"(Open {_TOP})",))

ALL_PAIRS: dict[str, HandoffPair] = {**LH_PAIRS, LEGACY_PAIR.key: LEGACY_PAIR}
DEFAULT_ORDER: tuple[str, ...] = ("lh07", "lh01", "lh09", "lh05", "lh02", "lh05b")


def get_pair(key: str) -> HandoffPair:
    if key not in ALL_PAIRS:

        raise NotFound(key, list(ALL_PAIRS))
    return ALL_PAIRS[key]
