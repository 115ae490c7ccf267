"""The episode-stream benchmark's set-up and report, without the simulator: the bad setting is really
applied (and only in the bad arms), arms stay in their private home, a withdrawn TAMP type is
unknown to the planner until an extension puts it back, and the report computes the curve's gap and
flags any kept update that lowered validated success."""

from __future__ import annotations

import os

import pytest

from lab.bench.evolution import report_from
from lab.eval.stream import BAD_GRASP, configure_arm, private_home


def test_the_bad_arms_start_mis_set_and_the_reference_keeps_the_shipped_setting(tmp_path):
    from core.params import open_default_params
    from policies.tamp.knowledge import evolved_object_table

    for arm in ("reference", "off", "on"):
        configure_arm(tmp_path / arm, arm)
    with private_home(tmp_path / "reference"):
        assert open_default_params().get(BAD_GRASP[0]) == 0.0
        assert "cream_cheese" in evolved_object_table().objects
    for arm in ("off", "on"):
        with private_home(tmp_path / arm):
            assert open_default_params().get(BAD_GRASP[0]) == pytest.approx(BAD_GRASP[1])
            table = evolved_object_table()
            assert "cream_cheese" not in table.objects and "akita_black_bowl" in table.objects
            shipped_z = 0.040
            assert table.objects["akita_black_bowl"].grasp.offset[2] == pytest.approx(shipped_z + BAD_GRASP[1])


def test_an_extension_puts_a_withdrawn_type_back_with_the_learned_grasp(tmp_path):
    from policies.tamp.knowledge import evolved_object_table
    from tools.evolution.tamp_overlay import open_overlay, with_object_type

    configure_arm(tmp_path, "on")
    spec = {"description": "learned", "grasp": {"offset": [0.001, 0.0, 0.003], "yaw": 0.0, "align_to_object": True},
            "place": {"rest_height": 0.01}, "learned_from": 3}
    with private_home(tmp_path):
        ov = open_overlay()
        before = ov.version
        ov.commit(with_object_type(ov.state, "cream_cheese", spec), "extend")
        assert evolved_object_table().objects["cream_cheese"].grasp.offset == pytest.approx((0.001, 0.0, 0.003))
        ov.rollback(before, "undo")
        assert "cream_cheese" not in evolved_object_table().objects  # rollback restores the withdrawn state


def test_private_home_restores_the_callers_environment(tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOHARNESS_HOME", str(tmp_path / "user"))
    monkeypatch.setenv("ROBOHARNESS_MEMORY_DB", str(tmp_path / "user.sqlite"))
    with private_home(tmp_path / "arm"):
        assert os.environ["ROBOHARNESS_HOME"] == str(tmp_path / "arm")
        assert "ROBOHARNESS_MEMORY_DB" not in os.environ  # the arm's memory is its own
    assert os.environ["ROBOHARNESS_HOME"] == str(tmp_path / "user")
    assert os.environ["ROBOHARNESS_MEMORY_DB"] == str(tmp_path / "user.sqlite")


def test_an_unknown_arm_is_refused(tmp_path):
    with pytest.raises(ValueError, match="unknown arm"):
        configure_arm(tmp_path, "sideways")


def _episode(arm, k, progress, changes=()):
    return {"arm": arm, "pass": k, "task": "lh07_stove_bowl_wine", "seed": 0, "success": False,
            "progress": progress, "error": None, "subtasks": [{"success": progress > 0}],
            "changes_in_episode": list(changes), "seconds": 1.0}


def _change(cid, status, before, after):
    return {"id": cid, "mechanism": "policy_adaptation.grasp", "target": "tamp.grasp_z_offset.akita_black_bowl",
            "status": status, "reason": "r", "change": {"from": 0.02, "to": 0.015},
            "validation": {"test": "exact McNemar (paired seeds)", "n_pairs": 2, "success_before": before,
                           "success_after": after, "improved_pairs": 0, "worsened_pairs": 0, "p_value": 1.0}}


def _result(on_changes):
    curves = {"reference": {"progress": [0.5, 0.5, 0.5], "success": [0, 0, 0], "subtask_success": [1, 1, 1]},
              "off": {"progress": [0.0, 0.0, 0.0], "success": [0, 0, 0], "subtask_success": [0, 0, 0]},
              "on": {"progress": [0.25, 0.5, 0.5], "success": [0, 0, 0], "subtask_success": [0.5, 1, 1]}}
    arms = {"reference": {"episodes": [_episode("reference", k, 0.5) for k in (1, 2, 3)], "changes": [],
                          "declined": [], "setting": {}},
            "off": {"episodes": [_episode("off", k, 0.0) for k in (1, 2, 3)], "changes": [], "declined": [],
                    "setting": {}},
            "on": {"episodes": [_episode("on", 1, 0.25, [c["id"] for c in on_changes])]
                   + [_episode("on", k, 0.5) for k in (2, 3)], "changes": on_changes, "declined": [], "setting": {}}}
    return {"stream": [{"task": "lh07_stove_bowl_wine", "seed": 0}], "passes": 3, "seeded_memory": {},
            "curves": curves, "arms": arms, "seconds": 1.0}


def test_the_report_gives_the_final_gap_and_where_each_update_was_kept():
    rep = report_from(_result([_change(1, "kept", 0.0, 0.0), _change(2, "kept", 0.0, 1.0)]))
    assert rep.figures["on_final_gap_to_reference_points"] == 0.0 and rep.figures["target_met"]
    assert rep.figures["off_final_gap_to_reference_points"] == 50.0
    assert rep.figures["kept_updates_that_lowered_validated_success"] == 0
    on_pass1 = next(r for r in rep.rows if r["arm"] == "on" and r["pass"] == 1)
    assert "#1" in on_pass1["updates_kept"] and "#2" in on_pass1["updates_kept"]
    assert [u["p_value"] for u in rep.figures["updates"]["on"]] == [1.0, 1.0]


def test_the_report_flags_a_kept_update_that_lowered_validated_success():
    rep = report_from(_result([_change(1, "kept", 1.0, 0.5), _change(2, "rejected", 1.0, 0.0)]))
    assert rep.figures["kept_updates_that_lowered_validated_success"] == 1  # a rejected one does not count


@pytest.mark.slow
@pytest.mark.sim
def test_with_evolution_on_the_agent_recovers_the_bowl_and_the_cream_cheese_in_real_episodes():
    """The quick stream (lh07 seed 0) twice with evolution on, in MuJoCo through MCP: the mis-set grasp
    is adapted and cream cheese put back in TAMP's domain, each kept only after paired validation;
    the wine bottle's type, derived from its perceived shape, is kept too (TAMP lays it along the
    rack). About 3-4 minutes. Since an unknown-type refusal proposes the extension at once and the grasp
    misses twice in one episode (a retry), both
    updates can land in the first pass: the curve must reach 3 of 4 stages and never go down (the off
    arm, same bad settings without evolution, stays at 0: `roboharness bench evolution`)."""
    from lab.eval.stream import run_stream

    r = run_stream(quick=True, arms=("on",), passes=2, log=lambda m: None)
    progress = r["curves"]["on"]["progress"]
    # 3 of 4 stages: the bowl, the cheese and the wine (since TAMP lays a bottle along the rack, the type
    # derived from its perceived shape passes validation)
    assert progress == sorted(progress) and progress[-1] == pytest.approx(0.75)
    kept = [c for c in r["arms"]["on"]["changes"] if c["status"] == "kept"]
    assert {c["mechanism"] for c in kept} >= {"policy_adaptation.grasp", "policy_adaptation.domain"}
    assert all(c["validation"]["success_after"] >= c["validation"]["success_before"] for c in kept)
    # the wine bottle's type from its perceived shape is proposed and kept on validation
    wine = [c for c in r["arms"]["on"]["changes"] if "wine_bottle" in str(c.get("target"))]
    assert any(c["status"] == "kept" for c in wine), wine
