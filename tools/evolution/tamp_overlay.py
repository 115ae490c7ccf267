"""Evolved TAMP knowledge: object types added to the planner's domain, as a versioned overlay on
the shipped object table (policies/tamp/objects.yaml stays untouched).

PDDLLM-like symbolic extension adds an object type (so the planner marks its instances graspable)
with a grasp model learned from successful rollouts of another policy. (SIMPACT-like grasp
adaptation lives in the parameter store: tamp.grasp_{x,z}_offset.<object type>.)
"""

from __future__ import annotations

import copy
from pathlib import Path
from typing import Any

from core.versioned import VersionedDoc
from policies.tamp.knowledge import apply_overlay, overlay_path  # noqa: F401 (re-exported)


def open_overlay(path: Path | None = None) -> VersionedDoc:
    return VersionedDoc(path or overlay_path(), "tamp-overlay", {"objects": {}})


def with_object_type(overlay: dict[str, Any], obj_type: str, spec: dict[str, Any],
                     section: str = "objects") -> dict[str, Any]:
    """The overlay with one type added: a movable type (``objects``) or a receptacle object, typed like a
    fixture with named regions (``fixtures``)."""
    new = copy.deepcopy(overlay)
    new.setdefault(section, {})[obj_type] = spec
    return new
