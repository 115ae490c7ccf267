"""The validate-or-roll-back path of every mechanism, with a small real evaluator standing in for the
simulator: success of a seed is a deterministic function of the current parameter value."""

import pytest

from core.errors import InvalidInput, InvalidState
from core.params import ParamStore
from policies.cards import CardRepository
from sim.subtasks import Subtask
from tools.evolution.manager import EvolutionManager, Stores
from tools.evolution.paired import ValidationSet
from tools.evolution.rules import RuleStore, parse_rule
from tools.evolution.tamp_overlay import apply_overlay, open_overlay
from tools.evolution.validation import PairedResult

VS = ValidationSet("libero_goal", "put_the_bowl_on_the_plate", "tamp",
                   Subtask("pick_place_on", "akita_black_bowl_1", "plate_1"), (0, 1, 2, 3, 4, 5))


def evaluator(params, good_value):
    """Seeds succeed more often the closer bridge.epsilon is to good_value (a known optimum)."""

    def outcome(seed):
        dist = abs(float(params.get("bridge.epsilon")) - good_value)
        return (seed * 0.037) % 0.1 >= dist * 2  # deterministic per seed

    def validate(vs, apply, revert, progress=None, cancelled=None):
        before = tuple(outcome(s) for s in vs.seeds)
        apply()
        after = tuple(outcome(s) for s in vs.seeds)
        return PairedResult(vs.seeds, before, after), []

    return validate


@pytest.fixture
def stores(tmp_path):
    import shutil

    from core.paths import POLICY_CARDS_DIR

    cards_dir = tmp_path / "cards"
    shutil.copytree(POLICY_CARDS_DIR, cards_dir)
    return Stores(ParamStore(tmp_path / "params.json"), RuleStore(tmp_path / "rules.json"),
                  open_overlay(tmp_path / "overlay.json"), CardRepository(cards_dir, tmp_path / "card_history"))


def test_an_update_that_helps_is_kept_and_one_that_hurts_is_rolled_back(stores, tmp_path):
    start = stores.params.get("bridge.epsilon")
    m = EvolutionManager(stores, tmp_path / "log.json", validate=evaluator(stores.params, good_value=0.1))
    kept = m.tune_parameter("bridge.epsilon", "decrease", "too loose", VS)
    assert kept["status"] == "kept" and stores.params.get("bridge.epsilon") < start
    assert kept["validation"]["test"].startswith("exact McNemar")
    here = stores.params.get("bridge.epsilon")
    rejected = m.tune_parameter("bridge.epsilon", "increase", "try the other way", VS)
    assert rejected["status"] == "rejected"
    assert stores.params.get("bridge.epsilon") == here  # a rejected update leaves everything as it was


def test_rollback_restores_the_exact_previous_state_and_is_logged(stores, tmp_path):
    before = stores.params.snapshot()
    m = EvolutionManager(stores, tmp_path / "log.json", validate=evaluator(stores.params, good_value=0.1))
    change = m.tune_parameter("bridge.epsilon", "decrease", "too loose", VS)
    m.rollback(change["id"], "operator asked")
    assert stores.params.snapshot() == before
    assert m.changes()[-1]["status"] == "rolled_back"
    with pytest.raises(InvalidState):
        m.rollback(change["id"], "twice")


def test_behavioural_updates_need_a_validation_set(stores, tmp_path):
    m = EvolutionManager(stores, tmp_path / "log.json")
    with pytest.raises(InvalidInput) as exc:
        m.tune_parameter("bridge.epsilon", "decrease", "no evidence", None)
    assert exc.value.field == "validation"


KETCHUP = {"description": "ketchup", "stackable": False, "support_height": 0.01, "support_radius": 0.03,
           "grasp": {"offset": [0, 0, 0.02], "yaw": 0.0, "align_to_object": True, "approach_height": 0.08,
                     "lift_height": 0.12}, "place": {"rest_height": 0.01}}


def overlay_evaluator(stores, succeeds_with_type):
    """TAMP refuses an unknown type (every seed fails before); with the type, seeds succeed or not."""

    def validate(vs, apply, revert, progress=None, cancelled=None):
        known = lambda: "ketchup" in apply_overlay({"objects": {}}, stores.overlay.state)["objects"]  # noqa: E731
        before = tuple(known() and succeeds_with_type for _ in vs.seeds)
        apply()
        after = tuple(known() and succeeds_with_type for _ in vs.seeds)
        return PairedResult(vs.seeds, before, after), []

    return validate


def test_domain_extension_adds_a_type_to_the_effective_table_and_rolls_back(stores, tmp_path):
    m = EvolutionManager(stores, tmp_path / "log.json", validate=overlay_evaluator(stores, succeeds_with_type=True))
    entry = m.extend_domain("ketchup", KETCHUP, "unknown to TAMP", VS)
    assert entry["status"] == "kept" and entry["validation"]["success_after"] == 1.0
    assert "ketchup" in apply_overlay({"objects": {}}, stores.overlay.state)["objects"]
    m.rollback(entry["id"], "undo")
    assert "ketchup" not in apply_overlay({"objects": {}}, stores.overlay.state)["objects"]


def test_tamps_card_lists_a_type_while_its_domain_has_it(stores, tmp_path):
    """Routing reads the card: a kept extension puts the type among its objects (a new card version, with
    the reason), a rollback takes it out; a rejected one leaves the card as it was."""
    shipped = list(stores.cards.get("tamp").capabilities.objects)
    m = EvolutionManager(stores, tmp_path / "log.json", validate=overlay_evaluator(stores, succeeds_with_type=False))
    m.extend_domain("ketchup", KETCHUP, "unknown to TAMP", VS)
    assert stores.cards.get("tamp").capabilities.objects == shipped
    m = EvolutionManager(stores, tmp_path / "log.json", validate=overlay_evaluator(stores, succeeds_with_type=True))
    entry = m.extend_domain("ketchup", KETCHUP, "unknown to TAMP", VS)
    card = stores.cards.get("tamp")
    assert card.capabilities.objects == [*shipped, "ketchup"]
    assert "gained ketchup" in stores.cards.history("tamp")[-1]["reason"]
    m.rollback(entry["id"], "undo")
    assert stores.cards.get("tamp").capabilities.objects == shipped
    assert stores.cards.get("tamp").version == card.version + 1


def test_a_fixture_typed_like_one_with_drawers_tamp_pushes_shut_enters_its_card_for_closing(stores, tmp_path):
    """The white cabinet given the wooden one's model (drawers with a slide and a handle height): TAMP can push
    its drawers shut, so its card lists them for closing; the shipped fixtures' entries stay."""
    from policies.tamp.knowledge import default_object_table

    cabinet = default_object_table().fixtures["wooden_cabinet"].model_dump()
    card = stores.cards.get("tamp")
    stores.cards.save(card.model_copy(update={"capabilities": card.capabilities.model_copy(update={
        "objects": [*card.capabilities.objects, "wooden_cabinet top drawer (closing only)"]})}), "test set-up")
    before = list(stores.cards.get("tamp").capabilities.objects)

    def kept(vs, apply, revert, progress=None, cancelled=None):
        apply()
        return PairedResult(vs.seeds, (False,) * len(vs.seeds), (True,) * len(vs.seeds)), []

    m = EvolutionManager(stores, tmp_path / "log.json", validate=kept)
    assert m.extend_domain("white_cabinet", cabinet, "typed like the wooden cabinet", VS,
                           section="fixtures")["status"] == "kept"
    assert stores.cards.get("tamp").capabilities.objects == [
        *before, "white_cabinet top, middle and bottom drawers (closing only)"]


def test_a_container_and_the_object_carried_into_it_are_added_in_one_change(stores, tmp_path):
    """Neither is in the domain: validated one at a time, each would still be refused for the other."""

    def both_needed(vs, apply, revert, progress=None, cancelled=None):
        state = lambda: apply_overlay({"objects": {}}, stores.overlay.state)  # noqa: E731
        known = lambda: "ketchup" in state()["objects"] and "basket" in state().get("fixtures", {})  # noqa: E731
        before = tuple(known() for _ in vs.seeds)
        apply()
        return PairedResult(vs.seeds, before, tuple(known() for _ in vs.seeds)), []

    basket = {"regions": {"contain_region": {"kind": "receptacle", "offset": [0.0, 0.0, 0.15],
                                             "half_size": [0.07, 0.06]}}}
    m = EvolutionManager(stores, tmp_path / "log.json", validate=both_needed)
    entry = m.extend_domain("basket", basket, "unknown to TAMP", VS, section="fixtures",
                            also=(("ketchup", KETCHUP, "objects"),))
    assert entry["status"] == "kept" and entry["change"]["also"][0]["object_type"] == "ketchup"
    state = apply_overlay({"objects": {}}, stores.overlay.state)
    assert "ketchup" in state["objects"] and "basket" in state["fixtures"]
    m.rollback(entry["id"], "undo")
    state = apply_overlay({"objects": {}}, stores.overlay.state)
    assert "ketchup" not in state["objects"] and "basket" not in state.get("fixtures", {})


def test_a_domain_extension_that_never_succeeds_is_rejected_not_kept_as_a_tie(stores, tmp_path):
    """Refusing costs nothing; acting and failing disturbs the scene: a 0 -> 0 tie is not "not worse"."""
    m = EvolutionManager(stores, tmp_path / "log.json", validate=overlay_evaluator(stores, succeeds_with_type=False))
    entry = m.extend_domain("ketchup", KETCHUP, "unknown to TAMP", VS)
    assert entry["status"] == "rejected" and "strictly better" in entry["validation"]["rule"]
    assert "ketchup" not in apply_overlay({"objects": {}}, stores.overlay.state)["objects"]


def test_a_grasp_change_whose_validation_shows_no_failure_is_not_kept(stores, tmp_path):
    """Every validation run succeeds before and after: the set says nothing about the change, and kept
    ties would let a shared home's grasp offsets drift (lh07's cream cheese, for one)."""

    def all_succeed(vs, apply, revert, progress=None, cancelled=None):
        apply()
        return PairedResult(vs.seeds, (True,) * len(vs.seeds), (True,) * len(vs.seeds)), []

    m = EvolutionManager(stores, tmp_path / "log.json", validate=all_succeed)
    before = stores.params.get("tamp.grasp_z_offset.cream_cheese")
    entry = m.adapt_grasp("cream_cheese", "z", "decrease", "grasp slipped once", VS)
    assert entry["status"] == "rejected" and "some 'before' run failed" in entry["validation"]["rule"]
    assert stores.params.get("tamp.grasp_z_offset.cream_cheese") == before


def test_metadata_update_versions_the_card_and_rollback_restores_it(stores, tmp_path):
    m = EvolutionManager(stores, tmp_path / "log.json")
    v0 = stores.cards.get("tamp")
    entry = m.update_metadata("tamp", {"pick_place_on": {"attempts": 10, "successes": 9, "success_rate": 0.9,
                                                        "source": "memory"}},
                              {"pick_place_on": ["objects=ketchup_1"]}, "after ten rollouts")
    card = stores.cards.get("tamp")
    assert card.version == v0.version + 1
    assert card.historical_statistics.per_skill["pick_place_on"].successes == 9
    assert any("ketchup" in c for c in card.constraints)
    m.rollback(entry["id"], "undo")
    restored = stores.cards.get("tamp")
    assert restored.historical_statistics == v0.historical_statistics and restored.constraints == v0.constraints


def test_rules_are_validated_as_data(stores, tmp_path):
    m = EvolutionManager(stores, tmp_path / "log.json", validate=evaluator(stores.params, good_value=0.15))
    rule = parse_rule({"id": "cam_tamp", "description": "d", "when": {"perturbation": "camera"},
                       "prefer": "tamp"}, ["tamp", "bc_pickplace"])
    entry = m.add_rule(rule, "camera failures", VS)
    assert entry["status"] == "kept" and stores.rules.rules()[0]["id"] == "cam_tamp"


def test_a_parameter_change_on_which_every_run_fails_is_rejected_and_logged_so(stores, tmp_path):
    def all_fail(vs, apply, revert, progress=None, cancelled=None):
        apply()
        return PairedResult(vs.seeds, (False,) * len(vs.seeds), (False,) * len(vs.seeds)), []

    m = EvolutionManager(stores, tmp_path / "log.json", validate=all_fail)
    before = stores.params.get("bridge.epsilon")
    entry = m.tune_parameter("bridge.epsilon", "increase", "forced through", VS)
    assert entry["status"] == "rejected" and stores.params.get("bridge.epsilon") == before
    assert entry["validation"]["decision"] == {"kept": False, "because": "tie_without_success",
                                               "explanation": entry["validation"]["decision"]["explanation"]}
    assert "at least one success" in entry["validation"]["rule"]
