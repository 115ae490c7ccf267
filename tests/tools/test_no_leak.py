"""No tool gives the answer away: every tool and resource that returns task or scene metadata, called
through a real MCP client session on real LIBERO scenes, carries no zone name of the task file, no goal
predicate, no note of the task; the cards and prompts name no class, task, instance or zone; and the
evaluator's goal tool is not offered to an agent. A few tasks here (the ones whose files name zones
after their answers); every roboharness_lh and LIBERO suite task in the slow test."""

from __future__ import annotations

import anyio
import pytest

from sim.suites import LH_SUITE, LIBERO_SUITES, get_task, list_tasks
from sim.types import TaskSpec
from tests.tools.leaks import forbidden as forbidden_of
from tests.tools.leaks import found, general_leaks, read_everything, read_general

pytestmark = pytest.mark.sim

FEW = (
    ("roboharness_lh", "lh01_drawer_bowls"),
    ("roboharness_lh", "lh10_swap_bowl_popcorn"),
    (
        "libero_10",
        "LIVING_ROOM_SCENE6_put_the_white_mug_on_the_plate_and_put_the_chocolate_pudding_to_the_right_of_the_plate",
    ),
    ("libero_spatial", "pick_up_the_black_bowl_between_the_plate_and_the_ramekin_and_place_it_on_the_plate"),
)
# instance names the tool descriptions and the prompts use as examples of the name forms
EXAMPLES = {"akita_black_bowl_1", "plate_1", "flat_stove_1", "microwave_1", "ketchup_1", "cream_cheese_1",
            "wooden_cabinet_1", "kitchen_table_zone_1", "chocolate_pudding_1", "yellow_book_1"}


def _server(tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOHARNESS_HOME", str(tmp_path / "home"))
    from server.main import build_mcp

    return build_mcp()  # as an agent gets it: not started for evaluation


def _sweep(server, tasks: list[TaskSpec]) -> dict[str, list[str]]:
    from mcp import Client

    leaks: dict[str, list[str]] = {}

    async def main() -> None:
        async with Client(server) as client:
            for task in tasks:
                start = {"seed": 3, "init_state": 3} if task.suite in LIBERO_SUITES else {"seed": 3}
                bad = forbidden_of(task)
                for what, text in (await read_everything(client, task.suite, task, start)).items():
                    if hits := found(text, bad):
                        leaks[f"{task.suite}/{task.name}: {what}"] = hits

    try:
        anyio.run(main)
    finally:
        server.context.service("sessions").close_all()
    return leaks


def test_a_few_tasks_whose_files_name_zones_after_the_answer_leak_nothing(tmp_path, monkeypatch):
    tasks = [get_task(s, t) for s, t in FEW]
    assert any(forbidden_of(t) for t in tasks)  # the test has something to find
    assert _sweep(_server(tmp_path, monkeypatch), tasks) == {}


def test_cards_prompts_and_the_tool_list_name_no_class_task_instance_or_zone(tmp_path, monkeypatch):
    from mcp import Client

    server = _server(tmp_path, monkeypatch)
    tasks = [t for s in (*LIBERO_SUITES, LH_SUITE) for t in list_tasks(s)]
    got: dict[str, str] = {}

    async def main() -> None:
        async with Client(server) as client:
            got.update(await read_general(client))

    anyio.run(main)
    assert any(k.startswith("get_policy_card") for k in got) and any(k.startswith("prompt") for k in got)
    leaks = {}
    for what, text in got.items():
        card = "card" in what or "list_policies" in what
        allowed = set(LIBERO_SUITES) | (set() if card else EXAMPLES)  # suite names end in digits too
        if hits := general_leaks(text, tasks, allowed=allowed):
            leaks[what] = hits
    assert leaks == {}
    # no worked example walks through a task that is evaluated: no task's instruction of several steps
    # appears in a prompt (one-step ones, "turn on the stove", are every subtask's words too)
    steps = {t.instruction.lower().rstrip(".") for t in tasks if " and " in t.instruction}
    for what, text in got.items():
        if what.startswith(("prompt", "resource roboharness://prompts")):
            assert not [i for i in steps if i in text.lower()], what


def test_the_goal_tool_is_the_evaluators_only(tmp_path, monkeypatch):
    from server.main import build_mcp
    from server.settings import Settings

    monkeypatch.setenv("ROBOHARNESS_HOME", str(tmp_path / "home"))
    assert "get_goal_status" not in build_mcp().registry.names()
    assert "get_goal_status" in build_mcp(Settings(evaluation=True)).registry.names()


# every task, a suite (libero_90: a third of it) per test, so that each part runs in minutes
PARTS = [(s, 0, 10) for s in (LH_SUITE, *LIBERO_SUITES) if s != "libero_90"] + [
    ("libero_90", k, k + 30) for k in (0, 30, 60)
]


@pytest.mark.slow
@pytest.mark.parametrize(("suite", "first", "stop"), PARTS, ids=[f"{s}-{a}" for s, a, _ in PARTS])
def test_every_lh_and_libero_suite_task_leaks_nothing(suite, first, stop, tmp_path, monkeypatch):
    tasks = list_tasks(suite)[first:stop]
    assert len(tasks) == stop - first and sum(b - a for _, a, b in PARTS) == 140
    assert _sweep(_server(tmp_path, monkeypatch), tasks) == {}
