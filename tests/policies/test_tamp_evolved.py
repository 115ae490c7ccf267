"""What evolution changes is what TAMP uses: added object types and tuned grasp offsets."""

from core.params import ParamStore
from policies.tamp.knowledge import default_object_table, evolved_object_table
from policies.tamp.policy import TampPolicy
from tools.evolution.tamp_overlay import open_overlay, with_object_type

RAMEKIN = {"description": "ramekin, learned", "stackable": False, "support_height": 0.01, "support_radius": 0.03,
           "grasp": {"offset": [-0.04, 0.0, 0.02], "yaw": 1.5708, "align_to_object": False, "approach_height": 0.08,
                     "lift_height": 0.12}, "place": {"rest_height": 0.0}}


def test_without_evolution_the_table_is_the_shipped_one(tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOHARNESS_HOME", str(tmp_path))
    assert evolved_object_table(ParamStore(tmp_path / "p.json")) == default_object_table()


def test_an_added_type_and_a_tuned_grasp_offset_reach_the_planner(tmp_path, monkeypatch):
    monkeypatch.setenv("ROBOHARNESS_HOME", str(tmp_path))
    ov = open_overlay()
    ov.commit(with_object_type(ov.state, "glazed_rim_porcelain_ramekin", RAMEKIN), "learned from bc rollouts")
    params = ParamStore(tmp_path / "params.json")
    params.move("tamp.grasp_z_offset.akita_black_bowl", "decrease", "grasps slipped")
    table = evolved_object_table(params)
    assert table.object_type("glazed_rim_porcelain_ramekin_1") == "glazed_rim_porcelain_ramekin"
    base = default_object_table().objects["akita_black_bowl"].grasp.offset
    assert table.objects["akita_black_bowl"].grasp.offset[2] < base[2]
    monkeypatch.setattr("core.params.open_default_params", lambda: params)
    assert TampPolicy().table.object_type("glazed_rim_porcelain_ramekin_1") is not None
