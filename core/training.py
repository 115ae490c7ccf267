"""Trainers behind `roboharness train NAME`: each regenerates one shipped weight file with a fixed seed.

name -> "module:function"; the function is called as fn(tiny: bool, seed: int, out: str | None) -> int.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

TRAINERS: dict[str, str] = {
    "visual_encoder": "memory_store.visual_training:train",
    "bc_articulated": "policies.learned.training:train_articulated",
    "bc_pickplace": "policies.learned.training:train_pickplace",
}


def load_trainer(name: str) -> Callable[..., int]:
    from core.errors import NotFound

    if name not in TRAINERS:
        raise NotFound(name, TRAINERS)
    module, func = TRAINERS[name].split(":")
    return getattr(importlib.import_module(module), func)
