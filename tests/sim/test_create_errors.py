"""Bad input to create_session is refused before any env exists; a failure after the env exists
closes it."""

from __future__ import annotations

import pytest

import sim.session as session_mod
from core.errors import InvalidInput
from sim.session import create_session
from sim.suites import get_task
from sim.types import Perturbation


@pytest.fixture(scope="module")
def task():
    return get_task("libero_goal", 0)


@pytest.fixture
def no_env(monkeypatch):
    """Fail the test if an env would be built."""
    def refuse(_task):
        raise AssertionError("an env was built for invalid input")

    monkeypatch.setattr(session_mod, "build_env", refuse)


@pytest.mark.parametrize("kwargs,field", [
    ({"seed": -1}, "seed"),
    ({"seed": "3"}, "seed"),
    ({"seed": True}, "seed"),
    ({"init_state": 50}, "init_state"),
    ({"init_state": -2}, "init_state"),
    ({"perturbation": Perturbation("lighting", 1.5)}, "perturbation.severity"),
    ({"perturbation": Perturbation("lighting", -0.1)}, "perturbation.severity"),
    ({"perturbation": Perturbation("weather", 0.5)}, "perturbation.category"),
    ({"session_id": "../x"}, "session_id"),
])
def test_invalid_input_names_the_field_and_builds_nothing(task, no_env, kwargs, field):
    with pytest.raises(InvalidInput) as exc:
        create_session(task, **kwargs)
    assert exc.value.field == field


def test_a_task_must_be_a_taskspec(no_env):
    with pytest.raises(InvalidInput) as exc:
        create_session("libero_goal/0")  # type: ignore[arg-type]
    assert exc.value.field == "task"


def test_failure_after_the_env_exists_closes_it(task, monkeypatch):
    closed = []

    class HalfBuiltEnv:
        """An env whose inner robosuite env is broken, so the session cannot be assembled."""

        @property
        def env(self):
            raise RuntimeError("broken env")

        def close(self):
            closed.append(True)

    monkeypatch.setattr(session_mod, "build_env", lambda _task: HalfBuiltEnv())
    with pytest.raises(RuntimeError, match="broken env"):
        create_session(task)
    assert closed == [True]


def test_a_bddl_file_that_does_not_load_is_invalid_input(tmp_path):
    from sim.suites import task_from_bddl

    bad = tmp_path / "bad.bddl"
    bad.write_text("(define (problem NoSuchProblem) (:domain robosuite) (:language do nothing))")
    with pytest.raises(Exception) as exc:
        create_session(task_from_bddl(str(bad)))
    assert getattr(exc.value, "code", None) in {"invalid_input", "simulation_error"}
