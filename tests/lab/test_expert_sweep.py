"""The expert's per-skill success over 10 LIBERO initial states (slow: ~10 minutes on 2 cores).

The same sweep is `roboharness bench policies`; this test holds it to the single-skill target.
"""

from __future__ import annotations

import pytest

from lab.bench.policies import EXPERT_CASES, expert_rows

SINGLE_SKILLS = [c for c in EXPERT_CASES if c.name in (
    "bowl_on_plate", "bowl_on_stove", "bowl_on_cabinet", "open_middle_drawer", "open_top_drawer",
    "close_top_drawer", "turn_on_stove", "turn_off_stove")]


@pytest.mark.slow
@pytest.mark.sim
def test_expert_reaches_ninety_percent_on_single_skills(goal_session):
    rows = expert_rows(goal_session, range(10), tuple(SINGLE_SKILLS))
    low = {r["case"]: r["success_rate"] for r in rows if r["success_rate"] < 0.9}
    assert not low, low
