"""What each learned policy is trained on: its demo specs (scenes, skills, counts) and training config.

The two recipes differ on purpose, so the library's policies have overlapping but different
competence:

* ``bc_articulated`` — contact-rich skills (open/close each drawer of the libero_goal cabinet,
  turn the stove on/off, open/close the LIBERO-90 kitchen microwave) plus one pick-and-place
  (bowl -> plate), from LIBERO's default robot start, and the lh classes' articulated stages, some
  from a moved arm; drawers are opened from closed and from part way open. Single-step actions.
* ``bc_pickplace`` — pick-and-place only, over more objects and targets of the libero_goal scene,
  with 4-step action chunks executed with temporal ensembling.

Everything a recipe lacks (other scenes' fixtures, objects it never grasped, starts far from the
default robot configuration) is outside its data, and its measured success shows it.
"""

from __future__ import annotations

from dataclasses import dataclass

from lab.train.bc import TrainConfig
from lab.train.dataset import DemoSpec
from sim.subtasks import Subtask

GOAL_SCENE = ("libero_goal", "put_the_bowl_on_the_plate")
MICROWAVE_SCENE = ("libero_90", "KITCHEN_SCENE7_open_the_microwave")
DRAWER_OPEN_RANGE = (-0.16, -0.12)  # WoodenCabinet Open is joint < -0.14; start close demos around it
STOVE_ON_RANGE = (0.8, 1.6)
MICROWAVE_OPEN_RANGE = (-1.6, -1.2)
# The bottom drawer is left out: in the first collection the expert had kept no bottom-drawer demo
# after minutes of attempts (each failing to its step cap), so the clone has no data for it.
DRAWER_LEVELS = ("top", "middle")


@dataclass(frozen=True)
class Recipe:
    specs: tuple[DemoSpec, ...]
    tiny_specs: tuple[DemoSpec, ...]
    train: TrainConfig
    tiny_train: TrainConfig
    noise_levels: tuple[float, ...] = (0.0, 0.1, 0.2)


# Re-opening: a later policy's work (lh01's bowl placements) pushes an opened drawer back part way,
# to -0.137 m in lh01 seed 0, just short of Open (< -0.14). The opens from closed (0.0) did not cover
# that: the clone timed out there (400 steps). These demos start the drawer pushed part way shut.
PARTLY_OPEN_RANGE = (-0.13, -0.04)
PARTLY_OPEN = "partly_open"


def _drawer(skill: str, level: str, n: int, variant: str = "") -> DemoSpec:
    joint = f"wooden_cabinet_1_{level}_level"
    ranges = {"close": DRAWER_OPEN_RANGE, PARTLY_OPEN: PARTLY_OPEN_RANGE}
    rng = ranges.get(variant or skill)
    start = ((joint, *rng),) if rng else ()
    return DemoSpec(*GOAL_SCENE, Subtask(skill, f"wooden_cabinet_1_{level}_region"), n, start, variant=variant)


# roboharness_lh scenes (sim/lh_suite.py) put the cabinet, stove and microwave elsewhere than
# libero_goal; their articulated stages get demos in their own scenes. Stages that follow another
# policy's work also get demos whose arm starts where that policy leaves it (``arm_start``: a box of
# hand positions around the part, relative to its perceived position), since the default start is
# not where a handoff begins.
LH = "roboharness_lh"
_TOP = "wooden_cabinet_1_top_region"
# lh01's BDDL starts the drawer Closed, which LIBERO samples in [0, 0.005]; above ~0.002 the drawer sits
# 1-2 mm into the cabinet's base (measured contact g6/g11) and neither the expert's pull nor a pull
# with a 4 cm upward aim frees it: the grasp slips. The open demos start it at a free closed value.
LH_DRAWER_FREE_CLOSED = ("wooden_cabinet_1_top_level", 0.0, 0.0015)
LH_DRAWER_PARTLY_OPEN = ("wooden_cabinet_1_top_level", *PARTLY_OPEN_RANGE)
# Where TAMP's place leaves the hand: above the placed object, after its 10 cm retreat.
ABOVE_CABINET: tuple[tuple[float, float, float], tuple[float, float, float]] = ((-0.08, 0.0, 0.22), (0.08, 0.2, 0.33))
ABOVE_STOVE: tuple[tuple[float, float, float], tuple[float, float, float]] = ((-0.1, -0.1, 0.15), (0.1, 0.1, 0.28))
ABOVE_MICROWAVE: tuple[tuple[float, float, float], tuple[float, float, float]] = (
    (-0.08, -0.06, 0.25),
    (0.08, 0.06, 0.33),
)


def lh_articulated_specs(n: int = 10, n_drawer: int = 20, n_reopen: int = 16) -> tuple[DemoSpec, ...]:
    """The articulated stages of the lh classes: open the top drawer (lh01), close it after the bowl
    went in (lh05), turn the stove on (lh02, lh07), close the open microwave (lh04).

    lh01's open and lh05's moved-arm close get ``n_drawer`` demos: with 10 the moved-arm close was 3/5,
    and more top-drawer closes alone pulled lh01's open down (10/10 -> 6/10), so the open grows with it.
    lh01's re-open (the drawer pushed part way shut by the bowl placements) gets ``n_reopen`` from the
    default start and as many from a hand above the cabinet (where the bridge or TAMP leaves it). The
    drawer is empty in these demos (a spec sets joints, not objects); the policy's input does not see
    what lies in the drawer, only its joint value and the cabinet's pose."""
    top, stove, mw = Subtask("open", _TOP), Subtask("turn_on", "flat_stove_1"), Subtask("close", "microwave_1")
    return (
        DemoSpec(LH, "lh01_drawer_bowls", top, n_drawer, (LH_DRAWER_FREE_CLOSED,)),
        DemoSpec(LH, "lh01_drawer_bowls", top, n_reopen, (LH_DRAWER_PARTLY_OPEN,), variant=PARTLY_OPEN),
        DemoSpec(LH, "lh01_drawer_bowls", top, n_reopen, (LH_DRAWER_PARTLY_OPEN,), arm_start=ABOVE_CABINET,
                 variant=PARTLY_OPEN),
        DemoSpec(LH, "lh05_drawer_ketchup", Subtask("close", _TOP), n),
        DemoSpec(LH, "lh05_drawer_ketchup", Subtask("close", _TOP), n_drawer, arm_start=ABOVE_CABINET),
        DemoSpec(LH, "lh02_pan_stove", stove, n),
        DemoSpec(LH, "lh02_pan_stove", stove, n, arm_start=ABOVE_STOVE),
        DemoSpec(LH, "lh07_stove_bowl_wine", stove, n, arm_start=ABOVE_STOVE),
        DemoSpec(LH, "lh04_microwave_bowls", mw, n),
        DemoSpec(LH, "lh04_microwave_bowls", mw, n, arm_start=ABOVE_MICROWAVE),
    )


# Close demos per drawer level. With 6 per level the clone froze in front of the drawer (1/10 from the
# default start): closing starts from a spread of drawer states (-0.16..-0.12 m) opening does not have.
# The middle drawer has 16 (the expert's 8 cm approach keeps 16 of 18 in about a minute): the clone's
# middle close is 5/5 with them, 2/5 with 6. The top drawer has 32: from the most open starts (-0.15
# and beyond) the hand can catch on the open drawer's front edge on its way round to it and stay there
# pushing (the expert too, in some demos: one sat there 240 steps before slipping free), and 16 demos
# leave that row at 3/5. The expert's close comes out along the opening first and ends at the close
# (lab/expert/expert.py, _close_drawer), which closes top and middle 10/10 each on the same seeds.
CLOSE_PER_LEVEL = {"top": 32, "middle": 16}


# Re-open demos per drawer level (the drawer at -0.13..-0.04 m). With 16 each and 3000 training
# steps the clone re-opened top 4/10, middle 1/10 (seeds 1000..), stalling in front of the handle;
# 10000 steps on the same data: 9/10, 5/10. The middle got 16 more (see the training steps below).
REOPEN_PER_LEVEL = {"top": 16, "middle": 32}


# Open demos per drawer level (per_drawer) match the closes. Turning off: 15 demos 5/10, 30 7/10. With
# the revised drawer closes (shorter demos) the stove rows fell: 15 on, 30 off gave on 7/10 and 7/10,
# off 8/10 and 8/10 on seeds 1000.. and 2000.. (the weights before: on 8, 8; off 10, 9); 30 on: on 9, 9,
# off 9, 9; 30 on and 45 off: on 9, 9, off 10, 9.
def articulated_specs(n: int = 15, per_drawer: int = 16, n_off: int = 45, n_on: int = 30,
                      n_lh: int = 10) -> tuple[DemoSpec, ...]:
    """libero_goal from the default start, then the lh stages."""
    return (
        *(_drawer("open", lv, per_drawer) for lv in DRAWER_LEVELS),
        *(_drawer("open", lv, REOPEN_PER_LEVEL[lv], PARTLY_OPEN) for lv in DRAWER_LEVELS),
        *(_drawer("close", lv, CLOSE_PER_LEVEL[lv]) for lv in DRAWER_LEVELS),
        DemoSpec(*GOAL_SCENE, Subtask("turn_on", "flat_stove_1"), n_on),
        DemoSpec(*GOAL_SCENE, Subtask("turn_off", "flat_stove_1"), n_off,
                 (("flat_stove_1_button", *STOVE_ON_RANGE),)),
        DemoSpec(*GOAL_SCENE, Subtask("pick_place_on", "akita_black_bowl_1", "plate_1"), n),
        DemoSpec(*MICROWAVE_SCENE, Subtask("close", "microwave_1"), 8,
                 (("microwave_1_microjoint", *MICROWAVE_OPEN_RANGE),)),
        *lh_articulated_specs(n_lh),
    )


LH_SUITE = "roboharness_lh"
LH_TOP_DRAWER = "wooden_cabinet_1_top_region"
LH_TOP_OPEN = (("wooden_cabinet_1_top_level", -0.16, -0.145),)  # open enough to put things in
LH_TRAY = "wooden_tray_1_contain_region"
# The roboharness_lh pick-and-place subtasks outside TAMP's object set (policies/tamp/objects.yaml:
# bowl, plate, cream cheese) or its targets (drawer inside, tray, another object's top), each in the
# scene of the class that needs it, from the scene's seeded layout with LIBERO's default robot start.
LH_PICKPLACE: tuple[tuple[str, Subtask, tuple[tuple[str, float, float], ...]], ...] = (
    ("lh01_drawer_bowls", Subtask("pick_place_in", "akita_black_bowl_3", LH_TOP_DRAWER), LH_TOP_OPEN),
    ("lh02_pan_stove", Subtask("pick_place_on", "butter_1", "chefmate_8_frypan_1"), ()),
    ("lh02_pan_stove", Subtask("pick_place_on", "chocolate_pudding_1", "chefmate_8_frypan_1"), ()),
    ("lh03_stack_ramekin", Subtask("pick_place_on", "akita_black_bowl_1", "glazed_rim_porcelain_ramekin_1"), ()),
    ("lh04_microwave_bowls", Subtask("pick_place_on", "white_bowl_1", "akita_black_bowl_1"), ()),
    ("lh05_drawer_ketchup", Subtask("pick_place_on", "ketchup_1", "plate_1"), ()),
    ("lh06_open_drawer_retrieve", Subtask("pick_place_on", "akita_black_bowl_1", "plate_1"), ()),  # out of the drawer
    *(("lh08_tray_collect", Subtask("pick_place_in", obj, LH_TRAY), ())
      for obj in ("cookies_1", "alphabet_soup_1", "cream_cheese_1", "butter_1")),
    ("lh09_side_center_bowls", Subtask("pick_place_on", "glazed_rim_porcelain_ramekin_1",
                                       "flat_stove_1_cook_region"), ()),
)
# Left out: the privileged expert failed them when probed (2 attempts each, seeds 500-501, default
# start), so there are no demonstrations to clone:
LH_NO_EXPERT: dict[str, str] = {
    "lh02 frying pan -> stove": "0/2: the pan is wider than the hand and its handle is not grasped",
    "lh03 cookies -> top of the cabinet": "0/2: at lh03's start bowl 1 stands on the cabinet lid (the "
        "class moves it first) and the expert aims at the lid's centre, so the box lands on the bowl",
    "lh04 black bowl -> microwave top": "0/2: the bowl rests on the microwave but LIBERO's On stays false",
    "lh06 ramekin -> stove, cookies -> top drawer":
        "0/2 each in lh06's layout: objects sampled near x = 0 are at the top-down hand's reach limit "
        "(the arm stalls tilted above them; tipping the hand away from the robot made it worse)",
    "lh07 wine bottle -> rack": "0/2: released above the rack, the bottle does not settle On it",
    "lh10 swaps": "targets are table regions that perception does not report: no input can be built",
}


def lh_pickplace_specs(n: int = 10) -> tuple[DemoSpec, ...]:
    """Demos of :data:`LH_PICKPLACE` in their roboharness_lh scenes (layouts drawn by seed)."""
    return tuple(DemoSpec(LH_SUITE, task, st, n, joints) for task, st, joints in LH_PICKPLACE)


def pickplace_specs(n: int = 10) -> tuple[DemoSpec, ...]:
    # Cream cheese -> bowl is LIBERO's own "put the cream cheese in the bowl" goal, which is written
    # with On: LIBERO's In predicate raises for a bowl target (its object class has no in_box).
    return (
        DemoSpec(*GOAL_SCENE, Subtask("pick_place_on", "akita_black_bowl_1", "plate_1"), n),
        DemoSpec(*GOAL_SCENE, Subtask("pick_place_on", "akita_black_bowl_1", "flat_stove_1_cook_region"), n),
        DemoSpec(*GOAL_SCENE, Subtask("pick_place_on", "cream_cheese_1", "akita_black_bowl_1"), n),
        DemoSpec(*GOAL_SCENE, Subtask("pick_place_on", "cream_cheese_1", "plate_1"), n),
        *lh_pickplace_specs(n),
    )


RECIPES: dict[str, Recipe] = {
    "bc_articulated": Recipe(
        specs=articulated_specs(),
        tiny_specs=(DemoSpec(*GOAL_SCENE, Subtask("open", "wooden_cabinet_1_middle_region"), 1),),
        # The subtask's skill is an input because a drawer's open and close share states and their
        # instructions embed almost alike (~0.9 cosine); gripper labels lead closes by 3 steps
        # (bc.chunk_labels) because a clone without the lead stops just past the handle with the hand open.
        # 10000 steps with the re-open demos: fewer left re-opens from part way open unreliable
        # (the measured rows and their split are in policies/weights/bc_articulated.eval.json).
        train=TrainConfig(steps=10000, chunk=1, skill_input=True, gripper_lead=3),
        tiny_train=TrainConfig(steps=60, chunk=1, hidden=64, layers=2, skill_input=True, gripper_lead=3),
    ),
    "bc_pickplace": Recipe(
        specs=pickplace_specs(),
        tiny_specs=(DemoSpec(*GOAL_SCENE, Subtask("pick_place_on", "akita_black_bowl_1", "plate_1"), 1),),
        train=TrainConfig(steps=5000, chunk=4),  # 15 scenes x subtasks: ~4x the libero_goal-only data
        tiny_train=TrainConfig(steps=60, chunk=4, hidden=64, layers=2),
    ),
}
