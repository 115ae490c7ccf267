"""The capability matrix's plan: its axes (skill cases, starts, perturbations, seeds) and which part to measure."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from lab.dev_starts import MEASURE_SEED0
from sim.subtasks import Subtask
from sim.types import PERTURBATION_CATEGORIES

SEVERITY = 0.5
SEED0 = MEASURE_SEED0  # dev: the matrix feeds what routing and the cards are tuned on
BOWL = "akita_black_bowl_1"
TOP = "wooden_cabinet_1_top_region"
MIDDLE = "wooden_cabinet_1_middle_region"
NOMINAL = "nominal"


@dataclass(frozen=True)
class Cell:
    """One skill case of the matrix. ``prepare`` is expert scene set-up; ``prior`` is what another
    policy runs first for an ``after:<Q>`` start."""

    skill_type: str
    case: str
    subtask: Subtask
    prior: Subtask
    prepare: tuple[Subtask, ...] = ()
    max_steps: int = 500


_PRIOR_ARTICULATED = Subtask("open", MIDDLE, None, "open the middle drawer of the cabinet")
_PRIOR_PICK = Subtask("pick_place_on", BOWL, "plate_1", "put the bowl on the plate")
CELLS: tuple[Cell, ...] = (
    Cell("pick_place_known", "bowl_on_plate", _PRIOR_PICK, _PRIOR_ARTICULATED),
    Cell("pick_place_unknown", "wine_bottle_on_cabinet",
         Subtask("pick_place_on", "wine_bottle_1", "wooden_cabinet_1_top_side",
                 "put the wine bottle on top of the cabinet"), _PRIOR_ARTICULATED),
    Cell("open", "open_top_drawer", Subtask("open", TOP, None, "open the top drawer of the cabinet"), _PRIOR_PICK),
    Cell("close", "close_top_drawer", Subtask("close", TOP, None, "close the top drawer of the cabinet"),
         _PRIOR_PICK, prepare=(Subtask("open", TOP),)),
    Cell("turn_on", "turn_on_stove", Subtask("turn_on", "flat_stove_1", None, "turn on the stove"), _PRIOR_PICK),
    Cell("turn_off", "turn_off_stove", Subtask("turn_off", "flat_stove_1", None, "turn off the stove"),
         _PRIOR_PICK, prepare=(Subtask("turn_on", "flat_stove_1"),)),
)
PERTURBATIONS: tuple[str, ...] = (NOMINAL, *PERTURBATION_CATEGORIES)


@dataclass(frozen=True)
class Plan:
    """Which part of the matrix to measure."""

    policies: tuple[str, ...]
    cells: tuple[Cell, ...] = CELLS
    starts: tuple[str, ...] | None = None  # None: default + after:<every other policy>
    perturbations: tuple[str, ...] = PERTURBATIONS
    seeds: int = 10
    severity: float = SEVERITY

    def starts_for(self, policy: str) -> list[str]:
        if self.starts is not None:
            return [s for s in self.starts if s != f"after:{policy}"]
        return ["default"] + [f"after:{q}" for q in self.policies if q != policy]

    def size(self) -> int:
        return sum(len(self.starts_for(p)) for p in self.policies) * len(self.cells) * len(self.perturbations)


def quick_plan(policies: Sequence[str]) -> Plan:
    """One seed of the known-object pick-and-place and the stove, default start, nominal."""
    return Plan(tuple(policies), cells=(CELLS[0], CELLS[4]), starts=("default",), perturbations=(NOMINAL,), seeds=1)
