"""bc_libero's card is generated from its measured rows: nothing in it that the rows do not say."""

from __future__ import annotations

import json

import pytest

from core.errors import InvalidInput
from core.split import LIBERO_DEV_STATES
from lab.bench.libero_card import build_card, card_inputs, object_entries
from policies.cards import parse_card

META = {"tasks": ["libero_goal/0", "libero_goal/1"], "episodes": 50, "samples": 9000, "chunk": 4,
        "train_steps": 100, "train_seconds": 600.0, "loss_last": 0.01, "tasks_per_suite": {"libero_goal": 2},
        "states_trained": "0-24", "states_measured": "0-1"}


def _row(skill, obj, target, ok, kind, state=0):
    return {"suite": "libero_goal", "task": "t", "task_index": 0, "init_state": state, "skill": skill,
            "object": obj, "target": target, "kind": kind, "success": ok}


SUB = [_row("open", "wooden_cabinet_1_top_region", None, True, "open:drawer"),
       _row("open", "wooden_cabinet_1_middle_region", None, True, "open:drawer", 1),
       _row("close", "microwave_1", None, True, "close:microwave"),
       _row("turn_on", "flat_stove_1", None, True, "turn_on:flat_stove"),
       _row("pick_place_on", "akita_black_bowl_1", "plate_1", True, "pick_place_on:plate"),
       _row("pick_place_on", "wine_bottle_1", "wine_rack_1_top_region", False, "pick_place_on:wine_rack:top"),
       _row("pick_place_on", "wine_bottle_1", "wine_rack_1_top_region", False, "pick_place_on:wine_rack:top", 1)]
TASKS = [{"suite": "libero_goal", "task_index": 0, "init_state": 0, "success": True},
         {"suite": "libero_goal", "task_index": 1, "init_state": 0, "success": False}]


def test_objects_are_what_succeeded_in_the_forms_routing_reads():
    assert object_entries(SUB) == ["akita_black_bowl", "flat_stove knob", "wooden_cabinet top and middle drawers",
                                   "microwave door (closing only)"]


def test_the_card_counts_the_rows_and_lists_what_failed():
    card = build_card(SUB, TASKS, META)
    assert parse_card(card.to_markdown()).name == "bc_libero"
    stats = card.historical_statistics
    assert stats.per_skill["pick_place_on"].attempts == 3 and stats.per_skill["pick_place_on"].successes == 1
    assert stats.per_skill["whole_task:libero_goal"].successes == 1
    assert "wine_bottle" not in card.capabilities.objects
    assert any(c.startswith("fails on pick_place_on wine_bottle -> wine_rack_top_region") and c.endswith("0/2")
               for c in card.constraints)
    assert sum(r.attempts for r in stats.per_subtask) == len(SUB)
    assert all("/" not in r.scene and not r.object[-1].isdigit() for r in stats.per_subtask)  # kinds, not answers


def test_rows_from_trained_states_are_refused():
    weights = {"tasks": META["tasks"], "episodes": 50, "samples": 9000, "train_config": {"chunk": 4},
               "train_steps": 100, "train_seconds": 600.0, "loss_last": 0.01, "states": [1, 2]}
    with pytest.raises(InvalidInput) as err:
        card_inputs(weights, SUB, TASKS)  # SUB has a row at state 1
    assert err.value.field == "rows" and "[1]" in err.value.message
    inputs = card_inputs({**weights, "states": [5, 6]}, SUB, TASKS)
    assert inputs["meta"]["states_trained"] == "5-6" and inputs["meta"]["states_measured"] == "0-1"


def test_the_shipped_card_is_what_its_measured_rows_give():
    from core.paths import POLICY_CARDS_DIR, WEIGHTS_DIR
    from lab.bench.libero_card import card_from_eval, eval_path
    from policies.learned.scene_model import load_scene_weights

    assert card_from_eval().to_markdown() == (POLICY_CARDS_DIR / "bc_libero.md").read_text()
    _, meta = load_scene_weights(WEIGHTS_DIR / "bc_libero.pt")
    blob = json.loads(eval_path().read_text())
    measured = {r["init_state"] for r in blob["subtask_rows"] + blob["task_rows"]}
    assert measured and not measured & set(meta["states"]) and measured <= set(LIBERO_DEV_STATES)
    assert blob["meta"]["episodes"] == meta["episodes"] and blob["meta"]["loss_last"] == meta["loss_last"]
