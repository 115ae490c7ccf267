from __future__ import annotations

import json
from pathlib import Path

import pytest

from core.errors import CorruptStore, InvalidInput, NotFound
from core.params import DEFAULT_SPECS, ParamSpec, ParamStore, open_default_params


@pytest.fixture()
def store(tmp_path: Path) -> ParamStore:
    return ParamStore(tmp_path / "params.json")


def test_defaults_are_on_their_grids_and_readable(store: ParamStore) -> None:
    for spec in DEFAULT_SPECS:
        if "<object>" not in spec.name:
            assert store.get(spec.name) == spec.default
    assert store.get("bridge.estimator") == "rank_svm"
    assert store.version == 0


def test_move_steps_one_bin_and_persists(store: ParamStore, tmp_path: Path) -> None:
    spec = store.spec("bridge.epsilon")
    i = spec.index(store.get("bridge.epsilon"))
    r = store.move("bridge.epsilon", "increase", "handoffs land outside support")
    assert r.new == spec.grid[i + 1] and r.old == spec.grid[i] and not r.at_edge
    assert r.version == 1
    reopened = ParamStore(tmp_path / "params.json")
    assert reopened.get("bridge.epsilon") == spec.grid[i + 1]
    assert reopened.history()[0].reason == "handoffs land outside support"


def test_move_clamps_at_both_edges_and_reports_it(store: ParamStore) -> None:
    spec = store.spec("bridge.lambda_motion")
    for _ in range(len(spec.grid) + 2):
        last = store.move("bridge.lambda_motion", "increase", "push up")
    assert last.at_edge and last.new == spec.grid[-1] and "top" in last.message
    versions = store.version
    for _ in range(len(spec.grid) + 2):
        last = store.move("bridge.lambda_motion", "decrease", "push down")
    assert last.at_edge and last.new == spec.grid[0] and "bottom" in last.message
    # Edge hits do not create versions: exactly len-1 steps each way.
    assert versions == len(spec.grid) - 1 - spec.index(spec.default)
    assert store.version == versions + len(spec.grid) - 1


def test_keep_changes_nothing(store: ParamStore) -> None:
    r = store.move("bridge.l", "keep", "fine as is")
    assert r.new == r.old and not r.at_edge and store.version == 0


def test_choice_parameter_moves_along_its_list(store: ParamStore) -> None:
    assert store.move("bridge.estimator", "increase", "try knn").new == "knn"


def test_rollback_restores_exact_previous_state(store: ParamStore, tmp_path: Path) -> None:
    store.move("bridge.epsilon", "increase", "a")
    store.set("bridge.k_vis", 16, "b")
    snap_v2 = dict(store.values())
    store.move("bridge.epsilon", "increase", "c")
    store.set("tamp.grasp_z_offset.akita_black_bowl_1", 0.01, "d")
    store.move("bridge.estimator", "increase", "e")
    assert store.values() != snap_v2
    rb = store.rollback(2, "c..e made it worse")
    assert rb.kind == "rollback" and rb.version == 6
    now = store.values()
    assert {k: now[k] for k in snap_v2} == snap_v2
    assert store.get("tamp.grasp_z_offset.akita_black_bowl_1") == 0.0
    assert ParamStore(tmp_path / "params.json").values() == now
    store.rollback(0, "all defaults")
    assert store.snapshot() == {}


def test_rollback_is_itself_reversible(store: ParamStore) -> None:
    store.set("bridge.epsilon", 0.3, "x")
    store.rollback(0, "undo")
    store.rollback(1, "undo the undo")
    assert store.get("bridge.epsilon") == 0.3


def test_template_members_start_at_default_and_move_independently(store: ParamStore) -> None:
    a = "tamp.grasp_z_offset.akita_black_bowl_1"
    b = "tamp.grasp_z_offset.plate_1"
    assert store.get(a) == 0.0
    store.move(a, "decrease", "grasp too high")
    assert store.get(a) == pytest.approx(-0.005)
    assert store.get(b) == 0.0


def test_bad_inputs_give_clear_errors(store: ParamStore) -> None:
    with pytest.raises(NotFound) as exc:
        store.get("bridge.epsilonn")
    assert "bridge.epsilon" in str(exc.value)
    with pytest.raises(InvalidInput):
        store.set("bridge.epsilon", 0.123, "off grid")
    with pytest.raises(InvalidInput):
        store.move("bridge.epsilon", "sideways", "x")  # type: ignore[arg-type]
    with pytest.raises(InvalidInput):
        store.move("bridge.epsilon", "increase", "  ")
    with pytest.raises(InvalidInput):
        store.rollback(99, "no such version")


def test_foreign_file_is_refused_and_left_untouched(tmp_path: Path) -> None:
    path = tmp_path / "params.json"
    path.write_text(json.dumps({"something": "else"}))
    with pytest.raises(CorruptStore):
        ParamStore(path)
    assert json.loads(path.read_text()) == {"something": "else"}


def test_invalid_spec_rejected() -> None:
    with pytest.raises(ValueError):
        ParamSpec("x", (1.0, 0.5), 1.0, "descending")
    with pytest.raises(ValueError):
        ParamSpec("x", (0.5, 1.0), 0.7, "default off grid")


def test_open_default_params_uses_data_home(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("ROBOHARNESS_HOME", str(tmp_path))
    s = open_default_params()
    s.move("bridge.l", "increase", "x")
    assert (tmp_path / "params.json").exists()
