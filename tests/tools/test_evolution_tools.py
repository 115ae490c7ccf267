"""The evolution tools over a real memory store: the trigger, metadata update, history, rollback,
and field-level errors for malformed or unsafe requests."""

from __future__ import annotations

import shutil

import numpy as np
import pytest

from core.errors import InvalidInput, NotFound
from core.paths import POLICY_CARDS_DIR
from memory_store.records import NodeRecord, TrajectoryRecord
from tools.catalog import build_registry
from tools.context import ToolContext
from tools.sessions import SessionManager


@pytest.fixture(scope="module")
def env(tmp_path_factory):
    from core.params import ParamStore
    from memory_store.db import MemoryStore
    from memory_store.encoders import SceneCNNEncoder, shared_text_encoder
    from policies.cards import CardRepository

    root = tmp_path_factory.mktemp("evolution_tools")
    mp = pytest.MonkeyPatch()
    mp.setenv("ROBOHARNESS_HOME", str(root))
    shutil.copytree(POLICY_CARDS_DIR, root / "shipped")
    store = MemoryStore(root / "memory.sqlite", shared_text_encoder(), SceneCNNEncoder(), image_mode="none")
    rng = np.random.default_rng(0)
    outcomes = [True, False, False, False]  # oldest first: one success, then three failures in a row
    for success in outcomes:
        nodes = [NodeRecord("put the ketchup on the plate", rng.normal(size=16), None, 0.05 * i) for i in range(4)]
        store.add_trajectory(TrajectoryRecord("tamp", "put the ketchup on the plate", "pick_place_on", nodes, success,
                                              {"scene": "lh05", "objects": ["ketchup_1", "plate_1"],
                                               "perturbation": "none"}))
    cards = CardRepository(root / "shipped", root / "history", evolved_dir=root / "cards")
    ctx = ToolContext({"memory": lambda: store, "cards": lambda: cards,
                       "params": lambda: ParamStore(root / "params.json"), "sessions": SessionManager})
    yield build_registry(("tools.evolution.tools",)), ctx, cards
    store.close()
    mp.undo()


def _call(reg, ctx, tool, **args):
    return reg.get(tool).handler(reg.validate(tool, args), ctx)


def test_three_failures_since_the_last_success_are_persistent_with_their_history(env):
    reg, ctx, _ = env
    r = _call(reg, ctx, "report_persistent_failure", policy="tamp", skill="pick_place_on", object_category="ketchup")
    assert r.persistent and r.failures_since_success == 3 and len(r.history) == 3
    r = _call(reg, ctx, "report_persistent_failure", policy="tamp", skill="pick_place_on", object_category="ketchup",
              threshold=4)
    assert not r.persistent


def test_metadata_update_writes_a_new_card_version_outside_the_shipped_folder_and_rolls_back(env):
    reg, ctx, cards = env
    before = cards.get("tamp")
    shipped_text = cards.directory.joinpath("tamp.md").read_text()
    out = _call(reg, ctx, "update_policy_metadata", policy="tamp", reason="three failures on ketchup", min_trials=3)
    assert out.kept
    after = cards.get("tamp")
    assert after.version == before.version + 1
    assert after.historical_statistics.per_skill["pick_place_on"].attempts == 4
    assert any("ketchup" in c for c in after.constraints)
    assert (cards.evolved_dir / "tamp.md").is_file()
    assert cards.directory.joinpath("tamp.md").read_text() == shipped_text  # the shipped card is untouched
    changes = _call(reg, ctx, "list_evolution_changes").changes
    assert changes[-1].mechanism == "metadata_update"
    _call(reg, ctx, "rollback_change", change_id=changes[-1].id, reason="undo")
    assert cards.get("tamp").constraints == before.constraints


@pytest.mark.parametrize("name,args,field", [
    ("tune_parameter", {"name": "bridge.epsilon", "direction": "sideways", "reason": "x y z"}, "direction"),
    ("tune_parameter", {"name": "bridge.epsilon", "direction": "increase", "reason": "no validation"}, "validation"),
    ("propose_routing_rule", {"rule": {"id": "r", "description": "d", "prefer": "tamp", "exec": "rm -rf /"},
                              "reason": "unsafe", "validation": {"suite": "libero_goal", "task": "t", "policy": "tamp",
                              "subtask": {"skill": "open", "obj": "x"},
                              "baseline_policy": "bc_articulated"}}, "rule.exec"),
    ("adapt_policy", {"policy": "bc_pickplace", "kind": "fine_tune", "object_type": "ketchup", "reason": "x y z",
                      "validation": {"suite": "s", "task": "t", "policy": "p",
                                     "subtask": {"skill": "open", "obj": "x"}}},
     "kind"),
])
def test_malformed_or_unsafe_requests_get_field_level_errors_and_change_nothing(env, name, args, field):
    reg, ctx, _ = env
    n_before = len(_call(reg, ctx, "list_evolution_changes").changes)
    with pytest.raises(InvalidInput) as exc:
        _call(reg, ctx, name, **args)
    assert exc.value.field == field
    assert len(_call(reg, ctx, "list_evolution_changes").changes) == n_before


def test_a_type_with_no_rollouts_to_learn_from_asks_for_an_instance_and_checks_it(env):
    """Memory holds only TAMP's own ketchup rollouts: nothing to learn a grasp from. Without a session
    and instance the error says what would let the server derive the type from perceived shape; an
    instance of another category is a field error. Nothing is recorded either way."""
    from core.errors import InvalidState

    reg, ctx, _ = env
    n_before = len(_call(reg, ctx, "list_evolution_changes").changes)
    args = {"policy": "tamp", "kind": "add_object_type", "object_type": "ketchup", "reason": "refused ketchup",
            "validation": {"suite": "roboharness_lh", "task": "lh05_drawer_ketchup", "policy": "tamp",
                           "subtask": {"skill": "pick_place_on", "obj": "ketchup_1", "target": "plate_1"}}}
    with pytest.raises(InvalidState, match="session_id and instance"):
        _call(reg, ctx, "adapt_policy", **args)
    with pytest.raises(InvalidInput) as exc:
        _call(reg, ctx, "adapt_policy", **args, session_id="s-1", instance="plate_1")
    assert exc.value.field == "instance"
    assert len(_call(reg, ctx, "list_evolution_changes").changes) == n_before
    with pytest.raises(InvalidInput, match="perceived shape") as exc:  # a support comes from a shape only
        _call(reg, ctx, "adapt_policy", **args, role="support")
    assert exc.value.field == "instance"
    with pytest.raises(InvalidInput, match="region") as exc:  # a receptacle needs the region's name
        _call(reg, ctx, "adapt_policy", **args, role="receptacle", session_id="s-1", instance="wooden_tray_1")
    assert exc.value.field == "region"
    with pytest.raises(InvalidInput, match="region") as exc:  # a region is a place on a support, not an object's
        _call(reg, ctx, "adapt_policy", **args, region="top_side", session_id="s-1", instance="ketchup_1")
    assert exc.value.field == "region"
    tray = {**args, "object_type": "wooden_tray", "role": "receptacle", "region": "contain_region",
            "session_id": "s-1", "instance": "wooden_tray_1"}
    for extra, field in (({"role": "object", "object_type": "ketchup", "instance": "ketchup_1",
                           "region": None}, "carried"),  # carried goes with a place target
                         ({"carried": {"object_type": "wooden_tray", "instance": "wooden_tray_1"}},
                          "carried.object_type"),  # not the target itself
                         ({"carried": {"object_type": "ketchup", "instance": "ketchup_1"}, "session_id": None},
                          "session_id")):  # both types are derived in a session
        with pytest.raises(InvalidInput) as exc:
            _call(reg, ctx, "adapt_policy", **{"carried": {"object_type": "ketchup", "instance": "ketchup_1"},
                                               **tray, **extra})
        assert exc.value.field == field
    from tools.evolution.tools import AdaptInput, _check_carried

    # a carried type the domain has gained since the caller read the card is no error: the target goes alone
    known = AdaptInput.model_validate({**tray, "carried": {"object_type": "akita_black_bowl",
                                                           "instance": "akita_black_bowl_1"}})
    assert known.carried is not None
    _check_carried(known, known.carried)
    assert len(_call(reg, ctx, "list_evolution_changes").changes) == n_before


def test_an_unknown_change_is_not_found_and_lists_the_changes(env):
    reg, ctx, _ = env
    with pytest.raises(NotFound) as exc:
        _call(reg, ctx, "rollback_change", change_id=999, reason="no such")
    assert exc.value.http_status == 404 and exc.value.field == "change_id"


SPEC = {"suite": "roboharness_lh", "task": "lh05_drawer_ketchup", "policy": "tamp",
        "subtask": {"skill": "pick_place_on", "obj": "ketchup_1", "target": "plate_1"}}


def _tune(reg, ctx, **validation):
    return _call(reg, ctx, "tune_parameter", name="bridge.epsilon", direction="increase", reason="a test",
                 validation={**SPEC, **validation})


def test_a_validation_spec_names_a_registered_task_never_a_path(env, tmp_path):
    """The side door: a BDDL file from anywhere as the validation task. It reads as an unknown task, and
    the error is the same whether or not the file exists (it says nothing about the file system)."""
    reg, ctx, _ = env
    real = tmp_path / "mine.bddl"
    real.write_text("(define (problem x))")
    messages = []
    for suite, task in (("bddl", str(real)), ("roboharness_lh", str(real)),
                        ("roboharness_lh", str(tmp_path / "absent.bddl")), ("roboharness_lh", "../../etc/passwd")):
        with pytest.raises(NotFound) as exc:
            _tune(reg, ctx, suite=suite, task=task[:128])
        assert exc.value.field == ("validation.suite" if suite == "bddl" else "validation.task")
        messages.append(exc.value.message.replace(task[:128], "<task>"))
    assert messages[1] == messages[2] == messages[3]  # a file that exists reads like one that does not
    assert "exist" not in messages[1] and "bddl_path" not in messages[1]


def test_the_seeds_and_a_short_budget_are_not_the_clients_to_choose(env):
    reg, ctx, _ = env
    with pytest.raises(InvalidInput, match="harness's own") as exc:
        _tune(reg, ctx, seeds=[0, 1])
    assert exc.value.field == "validation"
    with pytest.raises(InvalidInput) as exc:  # max_steps 10 once let 0/2 vs 0/2 keep any change
        _tune(reg, ctx, max_steps=10)
    assert exc.value.field == "validation.max_steps"
    vs = reg.validate("tune_parameter", {"name": "bridge.epsilon", "direction": "increase", "reason": "a test",
                                         "validation": SPEC}).validation.to_set(ctx)
    assert vs.seeds == (0, 1) and vs.max_steps == 400 and vs.task_spec.name == "lh05_drawer_ketchup"
