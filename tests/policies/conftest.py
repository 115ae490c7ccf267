"""One real LIBERO session (libero_goal scene) shared by every test of this package: an env costs
seconds and ~2 GB to build, and every libero_goal task has the same scene, so the tests pick their
subtasks freely and reset between rollouts."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from sim.port import SimSession


@pytest.fixture(scope="session")
def goal_session() -> Iterator[SimSession]:
    from sim.libero_setup import ensure_libero

    ensure_libero()
    from sim.session import create_session
    from sim.suites import get_task

    session = create_session(get_task("libero_goal", "put_the_bowl_on_the_plate"), seed=0, init_state=0)
    yield session
    session.close()


@pytest.fixture
def fresh(goal_session: SimSession):
    """The shared session reset to LIBERO initial state 0 (objects settled)."""
    goal_session.reset(seed=0, init_state=0)
    np.random.seed(0)
    return goal_session
