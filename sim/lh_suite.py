"""The ``roboharness_lh`` suite: the ten long-horizon task classes of the paper's Appendix A.1.

Each class is a BDDL problem in LIBERO's kitchen-table scene (``sim/bddl/roboharness_lh``), written
in LIBERO's own dialect so that LIBERO builds the scene, samples the initial placement per seed
(every movable object inside a region several centimetres wide, fixtures jittered by 2 cm) and
checks the goal with its own predicates. Referring expressions of the sentences ("the middle
bowl", "the side bowl", "the left bowl", "the bowl on the stove", "the open top drawer") hold for
every sample because the regions behind them are disjoint bands or start states, not luck.

The goal of each file is one conjunction; ``stages`` splits it in the order the sentence gives,
so that a session can report progress as the fraction of stages done. Approximations (where
LIBERO has no exact object or its predicates cannot say the sentence literally) are in the
comment at the top of each BDDL file and in ``TaskSpec.notes``.

This module imports nothing heavy: building the task list does not touch LIBERO or MuJoCo.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from core.errors import SimulationError
from sim.soft_reset import restore_fixture_frames  # noqa: F401 (part of this module's API)
from sim.types import TaskSpec

LH_SUITE = "roboharness_lh"
BDDL_DIR = Path(__file__).resolve().parent / "bddl" / LH_SUITE


@dataclass(frozen=True)
class _LHClass:
    name: str
    instruction: str  # the paper's sentence, verbatim
    stages: tuple[tuple[str, ...], ...]
    notes: str


_TOP = "wooden_cabinet_1_top_region"
_CLASSES: tuple[_LHClass, ...] = (
    _LHClass(
        "lh01_drawer_bowls",
        "Open the top drawer of the cabinet, place the middle bowl inside it, and place the "
        "remaining bowls on the plate.",
        ((f"(Open {_TOP})",),
         (f"(In akita_black_bowl_3 {_TOP})",),
         ("(On akita_black_bowl_2 kitchen_table_plate_area)",
          "(On akita_black_bowl_1 kitchen_table_plate_area)")),
        "Three bowls in disjoint y bands (left = -y, as in LIBERO and the agentview image); the "
        "middle one is akita_black_bowl_3. 'The remaining bowls on the plate' is checked as both "
        "bowls over the plate (On the kitchen_table_plate_area region: the plate's possible centres "
        "+-3 cm, between 0.2 and 10.7 cm above the table), in either order or stacked: LIBERO's "
        "On(bowl, plate) needs the bowl within 3 cm of the plate centre and touching the plate, "
        "which two 11 cm bowls on a 14 cm plate cannot both satisfy. The top drawer starts closed.",
    ),
    _LHClass(
        "lh02_pan_stove",
        "Place the butter and chocolate pudding in the pan, turn on the stove, and finally place "
        "the pan on the stove.",
        (("(On butter_1 chefmate_8_frypan_1)", "(On chocolate_pudding_1 chefmate_8_frypan_1)"),
         ("(TurnOn flat_stove_1)",),
         ("(On chefmate_8_frypan_1 flat_stove_1_cook_region)",)),
        "The pan is LIBERO's chefmate_8_frypan, which has no containment site: 'in the pan' is "
        "LIBERO's On(item, pan) (item above the basin centre, touching the pan, within 3 cm in "
        "xy; butter and pudding side by side fit).",
    ),
    _LHClass(
        "lh03_stack_ramekin",
        "Stack the bowl on the cabinet onto the ramekin, place the bowl on the stove onto the "
        "plate, and place the cookies on the cabinet.",
        (("(On akita_black_bowl_1 glazed_rim_porcelain_ramekin_1)",),
         ("(On akita_black_bowl_2 plate_1)",),
         ("(On cookies_1 wooden_cabinet_1_top_side)",)),
        "akita_black_bowl_1 starts on top of the wooden cabinet, akita_black_bowl_2 on the "
        "stove's burner (both sampled inside those sites). 'The cookies' is LIBERO's cookies box.",
    ),
    _LHClass(
        "lh04_microwave_bowls",
        "Place both bowls on the microwave and close the microwave.",
        (("(On akita_black_bowl_1 microwave_1)", "(On white_bowl_1 akita_black_bowl_1)"),
         ("(Close microwave_1)",)),
        "The bowls are one akita_black_bowl (10.7 cm) and one white_bowl (8.1 cm). 'Both on the "
        "microwave' is checked as the black bowl centred on top of the microwave (On "
        "akita_black_bowl_1 microwave_1: within 3 cm of its centre, touching it) with the white "
        "bowl nested in it, the only stable stack of the two. LIBERO's microwave top_side site "
        "floats 1.2 cm above the real top, so On(bowl, microwave_1_top_side) never holds for a "
        "resting bowl, and two bowls side by side cannot both be within 3 cm of the centre. The "
        "microwave starts open.",
    ),
    _LHClass(
        "lh05_drawer_ketchup",
        "Place the bowl in the top drawer, close the drawer, and place the ketchup on the plate.",
        ((f"(In akita_black_bowl_1 {_TOP})",),
         (f"(Close {_TOP})",),
         ("(On ketchup_1 plate_1)",)),
        "The top drawer starts open: the sentence has no opening step.",
    ),
    _LHClass(
        "lh06_open_drawer_retrieve",
        "Place the ramekin on the stove, retrieve the Akita black bowl from the open top drawer "
        "of the wooden cabinet and place it on the plate, and place the cookies in the open "
        "drawer.",
        (("(On glazed_rim_porcelain_ramekin_1 flat_stove_1_cook_region)",),
         ("(On akita_black_bowl_1 plate_1)",),
         (f"(In cookies_1 {_TOP})",)),
        "The top drawer starts open with the bowl inside it; 'the cookies' is LIBERO's cookies box.",
    ),
    _LHClass(
        "lh07_stove_bowl_wine",
        "Place the bowl on the stove, turn on the stove, place the cream cheese on the bowl, and "
        "place the wine on the rack.",
        (("(On akita_black_bowl_1 flat_stove_1_cook_region)",),
         ("(TurnOn flat_stove_1)",),
         ("(On cream_cheese_1 akita_black_bowl_1)",),
         ("(On wine_bottle_1 wine_rack_1_top_region)",)),
        "'The wine' is LIBERO's wine_bottle and 'the rack' its wine_rack (goal as in libero_goal's "
        "'put the wine bottle on the rack').",
    ),
    _LHClass(
        "lh08_tray_collect",
        "Collect the cookies, alphabet soup, cream cheese, and butter, and place them in the tray.",
        (("(In cookies_1 wooden_tray_1_contain_region)",),
         ("(In alphabet_soup_1 wooden_tray_1_contain_region)",),
         ("(In cream_cheese_1 wooden_tray_1_contain_region)",),
         ("(In butter_1 wooden_tray_1_contain_region)",)),
        "Kitchen table scene (LIBERO's own tray tasks use its living-room table, same objects); "
        "'the cookies' is LIBERO's cookies box, 'the tray' its wooden_tray.",
    ),
    _LHClass(
        "lh09_side_center_bowls",
        "Place the side bowl on the cabinet, the center bowl on the plate, and the ramekin on the "
        "stove.",
        (("(On akita_black_bowl_1 wooden_cabinet_1_top_side)",),
         ("(On akita_black_bowl_2 plate_1)",),
         ("(On glazed_rim_porcelain_ramekin_1 flat_stove_1_cook_region)",)),
        "The center bowl (akita_black_bowl_2) lies at the table centre; the side bowl "
        "(akita_black_bowl_1) in one of two regions, front-left or front-right, chosen per seed.",
    ),
    _LHClass(
        "lh10_swap_bowl_popcorn",
        "Switch the position of the left bowl and popcorn, and collect the other bowl on the "
        "cabinet.",
        (("(On akita_black_bowl_1 kitchen_table_popcorn_init_region)",),
         ("(On popcorn_1 kitchen_table_left_bowl_init_region)",),
         ("(On akita_black_bowl_2 wooden_cabinet_1_top_side)",)),
        "The left bowl (akita_black_bowl_1, left = -y) is always left of the other bowl. The swap "
        "is checked against the initial regions (6 x 6 cm each): the bowl must end inside the "
        "region the popcorn was sampled from and the popcorn inside the bowl's.",
    ),
)


def lh_tasks() -> list[TaskSpec]:
    """The ten classes as TaskSpecs, in the paper's order (index 0 … 9)."""
    tasks = []
    for index, cls in enumerate(_CLASSES):
        path = BDDL_DIR / f"{cls.name}.bddl"
        if not path.is_file():
            raise SimulationError(f"roboharness_lh BDDL file missing: {path} (is the package installed whole?)")
        tasks.append(TaskSpec(suite=LH_SUITE, name=cls.name, instruction=cls.instruction,
                              bddl_path=str(path), index=index, stages=cls.stages, notes=cls.notes))
    return tasks
