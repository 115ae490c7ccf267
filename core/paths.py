"""Where RoboHarness keeps things, and validation of names that become paths."""

from __future__ import annotations

import os
import re
from pathlib import Path

from core.errors import InvalidInput

PROJECT_ROOT = Path(__file__).resolve().parent.parent
POLICY_CARDS_DIR = PROJECT_ROOT / "policy_cards"
AGENT_PROMPTS_DIR = PROJECT_ROOT / "agent_prompts"
WEIGHTS_DIR = PROJECT_ROOT / "policies" / "weights"
VISUAL_ENCODER_WEIGHTS = PROJECT_ROOT / "memory_store" / "weights" / "visual_cnn.pt"

_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,127}$")


def data_home() -> Path:
    """Run-time state (memory database, recordings, LIBERO config). ROBOHARNESS_HOME overrides."""
    home = Path(os.environ.get("ROBOHARNESS_HOME", PROJECT_ROOT / ".roboharness"))
    home.mkdir(parents=True, exist_ok=True)
    return home


def cache_home() -> Path:
    """Derived data that is only ever a speed-up (it can be deleted at any time and is recomputed):
    ROBOHARNESS_CACHE, else $XDG_CACHE_HOME/roboharness, else ~/.cache/roboharness."""
    explicit = os.environ.get("ROBOHARNESS_CACHE")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "roboharness"


def validate_name(value: str, field: str = "name") -> str:
    """A name that becomes part of a path: letters, digits, '_', '-', '.', no traversal."""
    if not isinstance(value, str) or not _NAME.match(value) or ".." in value:
        raise InvalidInput(
            f"{field} must be 1-128 characters of letters, digits, '_', '-' or '.', not starting with "
            f"a dot and without '..'; got {value!r}",
            field=field,
        )
    return value
