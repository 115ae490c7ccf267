"""The names regions go by outside the simulator: a fixture's own sites keep theirs, workspace zones get
neutral ones. Checked on every BDDL problem of the five LIBERO suites and roboharness_lh (140 files)
with LIBERO's own parser, without building a scene: no reported name carries the name the task's
author gave a zone (``left_bowl_init_region``, ``popcorn_init_region``, ``plate_right_region``)."""

from __future__ import annotations

import re

import pytest

from sim.regions import is_zone, public_names
from sim.suites import LH_SUITE, LIBERO_SUITES, list_tasks

SUITES = (*LIBERO_SUITES, LH_SUITE)


def test_fixture_sites_keep_their_names_and_zones_are_numbered_left_to_right() -> None:
    regions = {
        "kitchen_table_popcorn_init_region": {"target": "kitchen_table", "ranges": [[-0.02, 0.0, 0.04, 0.06]]},
        "kitchen_table_left_bowl_init_region": {"target": "kitchen_table", "ranges": [[-0.02, -0.2, 0.04, -0.14]]},
        "kitchen_table_behind_region": {"target": "kitchen_table", "ranges": [[-0.3, 0.0, -0.2, 0.06]]},
        "wooden_cabinet_1_top_region": {"target": "wooden_cabinet_1", "ranges": []},
    }
    assert public_names(regions) == {"kitchen_table_left_bowl_init_region": "kitchen_table_zone_1",
                                     "kitchen_table_behind_region": "kitchen_table_zone_2",
                                     "kitchen_table_popcorn_init_region": "kitchen_table_zone_3",
                                     "wooden_cabinet_1_top_region": "wooden_cabinet_1_top_region"}
    assert is_zone("kitchen_table_zone_3") and not is_zone("wooden_cabinet_1_top_region")


def _problems() -> list[tuple[str, str, dict]]:
    from sim.libero_setup import ensure_libero

    ensure_libero()  # before LIBERO's first import: it writes the config LIBERO would otherwise ask for
    from libero.libero.envs.bddl_utils import robosuite_parse_problem

    return [(t.suite, t.name, robosuite_parse_problem(t.bddl_path)) for s in SUITES for t in list_tasks(s)]


@pytest.fixture(scope="module")
def problems() -> list[tuple[str, str, dict]]:
    return _problems()


def test_every_task_files_zone_names_are_hidden_and_its_fixture_sites_kept(problems) -> None:
    assert len(problems) == 140
    for suite, task, info in problems:
        names = public_names(info["regions"])
        assert set(names) == set(info["regions"]), task
        assert len(set(names.values())) == len(names), f"{task}: two regions would share a name"
        reported = " ".join(names.values())
        for site, r in info["regions"].items():
            if not r["ranges"]:
                assert names[site] == site, task  # a fixture's own site
                continue
            bare = site[len(r["target"]) + 1:]  # the author's name of the zone
            assert is_zone(names[site]), (task, site)
            assert not re.search(rf"(?<![a-z0-9_]){re.escape(bare)}(?![a-z0-9_])", reported), (suite, task, bare)
            assert site not in names.values(), (task, site)


def test_the_zones_goals_name_get_no_name_of_their_own(problems) -> None:
    """A goal region (what the task checks) is one more numbered zone: nothing in its name says goal."""
    goal_zones = 0
    for _, task, info in problems:
        names = public_names(info["regions"])
        for pred in info["goal_state"]:
            for arg in pred[1:]:
                if arg in names and info["regions"][arg]["ranges"]:
                    goal_zones += 1
                    assert is_zone(names[arg]), (task, arg)
    assert goal_zones >= 10  # LIBERO's "to the right of the plate" tasks, lh01's plate area, lh10's swap
