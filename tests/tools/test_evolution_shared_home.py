"""Evolution stores shared by several processes (eval workers on one ROBOHARNESS_HOME): no process's
change is lost to another's stale copy, and an update under validation is seen only by the process that
validates it — a rejected one writes nothing and undoes nobody else's change."""

import json
import multiprocessing as mp
import subprocess
import sys
from pathlib import Path

from core.params import ParamStore
from core.versioned import VersionedDoc
from sim.subtasks import Subtask
from tools.evolution.manager import EvolutionManager, Stores
from tools.evolution.paired import ValidationSet
from tools.evolution.rules import RuleStore
from tools.evolution.tamp_overlay import open_overlay, with_object_type
from tools.evolution.validation import PairedResult

VS = ValidationSet("libero_goal", "put_the_bowl_on_the_plate", "tamp",
                   Subtask("pick_place_on", "ramekin_1", "plate_1"), (0, 1))
SPEC = {"grasp": {"offset": [0.0, 0.0, 0.0]}, "place": {"rest_height": 0.02}}


def _append_many(path: str, tag: str, n: int) -> None:
    doc = VersionedDoc(path, "test-doc", {"items": []})  # opened once: its copy goes stale at once
    for i in range(n):
        doc.update(lambda s, i=i: {"items": s["items"] + [f"{tag}{i}"]}, f"{tag} {i}")


def test_two_processes_appending_to_one_doc_lose_nothing(tmp_path):
    path = str(tmp_path / "doc.json")
    ctx = mp.get_context("fork")
    procs = [ctx.Process(target=_append_many, args=(path, tag, 25)) for tag in ("a", "b")]
    for p in procs:
        p.start()
    for p in procs:
        p.join(60)
        assert p.exitcode == 0
    doc = VersionedDoc(path, "test-doc")
    assert sorted(doc.state["items"]) == sorted([f"a{i}" for i in range(25)] + [f"b{i}" for i in range(25)])
    assert doc.version == 50 and [v["version"] for v in doc.history()] == list(range(51))


def test_a_stale_instance_reads_and_builds_on_the_latest_version(tmp_path):
    a = VersionedDoc(tmp_path / "o.json", "tamp-overlay", {"objects": {}})
    b = VersionedDoc(tmp_path / "o.json", "tamp-overlay", {"objects": {}})
    a.update(lambda s: with_object_type(s, "ramekin", SPEC), "worker a")
    assert "ramekin" in b.state["objects"]  # b never reloaded by hand
    b.update(lambda s: with_object_type(s, "white_bowl", SPEC), "worker b")
    assert set(a.state["objects"]) == {"ramekin", "white_bowl"}


def test_parameter_stores_sharing_a_file_keep_both_changes(tmp_path):
    a, b = ParamStore(tmp_path / "params.json"), ParamStore(tmp_path / "params.json")
    a.move("bridge.epsilon", "decrease", "worker a")
    b.move("bridge.k_vis", "increase", "worker b")
    fresh = ParamStore(tmp_path / "params.json")
    assert fresh.get("bridge.epsilon") == a.get("bridge.epsilon") != ParamStore().get("bridge.epsilon")
    assert fresh.get("bridge.k_vis") == b.get("bridge.k_vis")
    assert fresh.version == 2


def _objects_read_by_another_process(path) -> list[str]:
    code = ("import json, sys, pathlib; from tools.evolution.tamp_overlay import open_overlay; "
            "print(json.dumps(sorted(open_overlay(pathlib.Path(sys.argv[1])).state['objects'])))")
    out = subprocess.run([sys.executable, "-c", code, str(path)], capture_output=True, text=True, check=True,
                         timeout=60, cwd=Path(__file__).resolve().parents[2])
    return json.loads(out.stdout)


def test_a_domain_extension_under_validation_is_seen_only_here_and_a_reject_undoes_no_one_else(tmp_path):
    path = tmp_path / "overlay.json"
    stores = Stores(ParamStore(tmp_path / "params.json"), RuleStore(tmp_path / "rules.json"), open_overlay(path), None)
    other_worker = open_overlay(path)  # another process's copy of the same file
    seen: dict[str, object] = {}

    def validate(vs, apply, revert, progress=None, cancelled=None):
        apply()
        # what this process's TAMP reads now (a fresh instance, as evolved_object_table opens one)
        seen["here"] = sorted(open_overlay(path).state["objects"])
        seen["other process"] = _objects_read_by_another_process(path)
        # meanwhile the other worker keeps a type of its own
        other_worker.update(lambda s: with_object_type(s, "white_bowl", SPEC), "other worker's kept change")
        return PairedResult(vs.seeds, (False, False), (False, False)), []  # a tie: rejected (strict rule)

    m = EvolutionManager(stores, tmp_path / "log.json", validate=validate)
    entry = m.extend_domain("ramekin", SPEC, "tamp refused it", VS)
    assert seen == {"here": ["ramekin"], "other process": []}
    assert entry["status"] == "rejected"
    assert sorted(open_overlay(path).state["objects"]) == ["white_bowl"]  # the other's change survives
    assert open_overlay(path).version == 1  # the rejected update wrote nothing


def test_a_kept_extension_is_committed_on_top_of_what_others_committed_meanwhile(tmp_path):
    path = tmp_path / "overlay.json"
    stores = Stores(ParamStore(tmp_path / "params.json"), RuleStore(tmp_path / "rules.json"), open_overlay(path), None)
    other_worker = open_overlay(path)

    def validate(vs, apply, revert, progress=None, cancelled=None):
        apply()
        other_worker.update(lambda s: with_object_type(s, "white_bowl", SPEC), "other worker")
        return PairedResult(vs.seeds, (False, False), (True, True)), []

    entry = EvolutionManager(stores, tmp_path / "log.json", validate=validate).extend_domain(
        "ramekin", SPEC, "tamp refused it", VS)
    assert entry["status"] == "kept" and entry["store_version_before"] == 1
    assert sorted(open_overlay(path).state["objects"]) == ["ramekin", "white_bowl"]


def test_a_parameter_under_validation_is_staged_and_a_reject_writes_nothing(tmp_path):
    stores = Stores(ParamStore(tmp_path / "params.json"), RuleStore(tmp_path / "rules.json"),
                    open_overlay(tmp_path / "overlay.json"), None)
    start = stores.params.get("bridge.epsilon")
    seen = {}

    def validate(vs, apply, revert, progress=None, cancelled=None):
        apply()
        seen["here"] = ParamStore(tmp_path / "params.json").get("bridge.epsilon")
        return PairedResult(vs.seeds, (True, True), (False, False)), []

    entry = EvolutionManager(stores, tmp_path / "log.json", validate=validate).tune_parameter(
        "bridge.epsilon", "increase", "try", VS)
    assert entry["status"] == "rejected" and seen["here"] > start
    assert stores.params.get("bridge.epsilon") == start and stores.params.version == 0
    assert not (tmp_path / "params.json").exists()


def test_the_planner_reads_a_staged_type_before_any_overlay_file_exists(tmp_path, monkeypatch):
    from policies.tamp.knowledge import evolved_object_table, overlay_path

    monkeypatch.setenv("ROBOHARNESS_HOME", str(tmp_path / "home"))
    ov = open_overlay()
    assert not overlay_path().exists() and "ramekin" not in evolved_object_table().objects
    ov.stage(lambda s: with_object_type(s, "ramekin", SPEC))
    try:
        assert "ramekin" in evolved_object_table().objects
    finally:
        ov.unstage()
    assert "ramekin" not in evolved_object_table().objects and not overlay_path().exists()


def test_a_move_past_the_grid_edge_kept_as_a_tie_writes_no_version(tmp_path):
    stores = Stores(ParamStore(tmp_path / "params.json"), RuleStore(tmp_path / "rules.json"),
                    open_overlay(tmp_path / "overlay.json"), None)
    stores.params.set("bridge.epsilon", 0.5, "at the top of its grid")

    def validate(vs, apply, revert, progress=None, cancelled=None):
        apply()
        return PairedResult(vs.seeds, (True, False), (True, False)), []

    entry = EvolutionManager(stores, tmp_path / "log.json", validate=validate).tune_parameter(
        "bridge.epsilon", "increase", "try", VS)
    assert entry["status"] == "kept" and entry["change"]["move"]["at_edge"]
    assert stores.params.version == 1 and entry["store_version_before"] == 1
