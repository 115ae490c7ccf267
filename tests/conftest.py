"""Fixtures shared across the tree: the real MiniLM and the shipped visual CNN (loaded once per
process), and one real LIBERO session of the libero_goal scene.

The whole run uses a data home of its own (ROBOHARNESS_HOME in a temporary folder), so no test reads
or writes the memory, parameters or evolved cards of the user's home, and test order cannot leak
rollouts from one test into another through it.

One throw-away PostgreSQL cluster (lab/pg_cluster.py) serves the whole run, started on first use:
the memory store's suite runs against it as well as against SQLite. Likewise one local Ray cluster
(2 CPUs; a start costs seconds) serves every test that runs work on Ray.

The LIBERO env costs seconds and ~2 GB to build, and every libero_goal task has the same scene, so
the tests that need one pick their subtasks freely and reset between rollouts.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator

import numpy as np
import pytest

from lab.pg_cluster import ThrowawayCluster
from memory_store.encoders import SceneCNNEncoder, shared_text_encoder
from sim.port import SimSession

_HOME = tempfile.mkdtemp(prefix="roboharness-tests-")


@pytest.fixture(autouse=True)
def _no_emergency_stop_outlives_its_test() -> Iterator[None]:
    """The emergency stop is one flag for the process (policies/safety.py). A test that sets it and
    does not release it (the fuzz test's schemathesis calls emergency_stop on the in-process server,
    and may run out of time before it calls release) would otherwise hold every later test's robot:
    a bridge then executes no step at all."""
    from policies.safety import EMERGENCY_STOP

    yield
    EMERGENCY_STOP.clear()


def pytest_configure(config: pytest.Config) -> None:
    os.environ["ROBOHARNESS_HOME"] = _HOME
    os.environ.pop("ROBOHARNESS_MEMORY_DB", None)
    os.environ.pop("ROBOHARNESS_MEMORY_URL", None)
    # the servers tests build load nothing in the background (tests/server/test_warm_up.py turns it on)
    os.environ.setdefault("ROBOHARNESS_WARM_UP", "0")


def pytest_unconfigure(config: pytest.Config) -> None:
    shutil.rmtree(_HOME, ignore_errors=True)


@pytest.fixture(scope="session")
def pg_cluster() -> Iterator[ThrowawayCluster]:
    with ThrowawayCluster() as cluster:
        yield cluster


@pytest.fixture(scope="session")
def ray_cluster() -> Iterator[None]:
    from lab.executor import RayExecutor

    owner = RayExecutor(workers=2)  # starts the local cluster; later RayExecutors in the run join it
    yield
    owner.close()


@pytest.fixture(scope="session")
def text_encoder():
    return shared_text_encoder()


@pytest.fixture(scope="session")
def visual_encoder():
    return SceneCNNEncoder()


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
