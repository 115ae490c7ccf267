"""The prompts an LLM agent reads mention only tools that exist, and document every tool."""

import re

from core.paths import AGENT_PROMPTS_DIR
from tools.catalog import build_registry

TOOL_WORD = re.compile(r"`([a-z][a-z0-9_]+)(?: \{|`)")


def mentioned(text):
    return {m for m in TOOL_WORD.findall(text) if "_" in m}


def test_prompts_mention_only_existing_tools():
    names = set(build_registry().names())
    non_tools = {"session_id", "bridge_id", "in_support", "out_of_competence", "invalid_input", "not_found",
                 "capacity_exceeded", "invalid_state", "no_admissible_target", "simulation_error", "bc_articulated",
                 "bc_pickplace", "pi05_libero", "roboharness_lh", "akita_black_bowl_1", "ketchup_1", "plate_1",
                 "wooden_cabinet_1_top_region", "pick_place_on", "pick_place_in", "turn_on", "turn_off",
                 "my_tasks", "cheese_drawer_stove", "cream_cheese_1", "cream_cheese", "wooden_cabinet_1",
                 "flat_stove_1", "flat_stove_1_cook_region", "kitchen_table_zone_1"}
    for path in AGENT_PROMPTS_DIR.glob("*.md"):
        # scene names (an instance "<category>_<n>", its regions "…_region", "…_side") are not tools
        unknown = {m for m in mentioned(path.read_text()) - names - non_tools
                   if not re.search(r"_\d+$|_region$|_side$", m)}
        assert not unknown, f"{path.name} mentions tools that do not exist: {sorted(unknown)}"


def test_every_tool_is_documented_in_the_guide():
    guide = (AGENT_PROMPTS_DIR / "tool_guide.md").read_text()
    missing = [n for n in build_registry().names() if f"`{n}`" not in guide]
    assert not missing, f"tools missing from agent_prompts/tool_guide.md: {missing}"
