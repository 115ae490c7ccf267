"""The privileged expert on LIBERO's microwave door (real MuJoCo, the roboharness_lh class-4 scene,
where the microwave starts open): it closes it by pushing the door round its hinge, and refuses,
before acting, to pull a closed door open (it has no motion for that)."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from core.errors import OutOfCompetence
from lab.expert.expert import PrivilegedExpert
from policies.runner import run_policy
from sim.port import SimSession
from sim.subtasks import Subtask

pytestmark = [pytest.mark.sim, pytest.mark.slow]
CLOSE = Subtask("close", "microwave_1", None, "close the microwave")


@pytest.fixture(scope="module")
def lh04() -> Iterator[SimSession]:
    from sim.session import create_session
    from sim.suites import get_task

    session = create_session(get_task("roboharness_lh", "lh04_microwave_bowls"), seed=1000)
    yield session
    session.close()


def test_expert_closes_the_open_microwave(lh04: SimSession) -> None:
    lh04.reset(seed=1001)
    assert not lh04.evaluate([CLOSE.predicate])[0].satisfied
    rollout = run_policy(lh04, PrivilegedExpert(lh04), CLOSE, max_steps=400, record=False)
    assert rollout.success, (rollout.message, rollout.policy_log)
    assert rollout.steps < 300


def test_expert_refuses_to_pull_a_closed_door_open(lh04: SimSession) -> None:
    lh04.reset(seed=1002)
    expert = PrivilegedExpert(lh04)
    run_policy(lh04, expert, CLOSE, max_steps=400, record=False)
    with pytest.raises(OutOfCompetence, match="pull hinged doors open"):
        expert.check(Subtask("open", "microwave_1"), lh04.observe())
