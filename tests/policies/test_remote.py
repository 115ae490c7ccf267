"""The remote-policy client against a real websocket server on loopback (openpi's wire format).

Both directions are checked: RemotePolicy ↔ our serve-policy server (a local policy served), the
pi0.5-style path (no RoboHarness metadata: images + state + prompt in, chunks out, executed
``execute_steps`` at a time), and openpi's own client against our server.
"""

from __future__ import annotations

import socket
from collections.abc import Iterator
from typing import Any

import numpy as np
import pytest

from core.errors import InvalidInput, OutOfCompetence, PolicyUnavailable
from policies import registry
from policies.port import Policy
from policies.remote import RemotePolicy, openpi_image, openpi_state
from policies.remote_server import LocalPolicyEndpoint, PolicyServer, local_policy_server
from sim.fake import FakeSession, get_task
from sim.subtasks import Subtask
from sim.types import ObjectPose, Observation

REACH = Subtask("pick_place_on", "cube_1", "plate_1", "put the cube on the plate")


class ReachPolicy(Policy):
    """A small real policy: servo the hand to above the perceived object, then stop. It refuses
    objects it does not perceive (before acting)."""

    name = "reach_above"

    def __init__(self) -> None:
        self.target: np.ndarray | None = None

    def check(self, subtask: Subtask, obs: Observation) -> None:
        if subtask.obj not in obs.perception:
            raise OutOfCompetence(f"{subtask.obj!r} is not perceived")

    def reset(self, subtask: Subtask, obs: Observation) -> None:
        self.check(subtask, obs)
        self.target = obs.perception[subtask.obj].position + np.array([0.0, 0.0, 0.10])

    def act(self, obs: Observation) -> np.ndarray | None:
        assert self.target is not None
        err = self.target - obs.robot_state[7:10]
        if np.linalg.norm(err) < 0.01:
            return None
        return np.concatenate([np.clip(err * 20.0, -1, 1), [0, 0, 0, -1.0]])


@pytest.fixture(scope="module")
def served() -> Iterator[PolicyServer]:
    registry.register("reach_above", ReachPolicy, replace=True)
    server = local_policy_server("reach_above", port=0).start()
    yield server
    server.shutdown()
    registry.unregister("reach_above")


def fake_session() -> FakeSession:
    return FakeSession(get_task("put_the_cube_on_the_plate"), seed=0)


def drive(policy: RemotePolicy, session: FakeSession, subtask: Subtask, budget: int = 200) -> int:
    obs = session.observe(cameras=policy.cameras, size=64)
    policy.check(subtask, obs)
    policy.reset(subtask, obs)
    for n in range(budget):
        action = policy.act(obs)
        if action is None:
            return n
        session.step(action)
        obs = session.observe(cameras=policy.cameras, size=64)
    raise AssertionError("the policy did not finish within the budget")


def test_client_reads_the_servers_metadata(served: PolicyServer) -> None:
    client = RemotePolicy(served.url, execute_steps=5, image_size=64)
    try:
        meta = client.connect()
        assert meta["roboharness"]["policy"] == "reach_above"
        assert client.speaks_roboharness
    finally:
        client.close()


def test_a_served_local_policy_runs_end_to_end(served: PolicyServer) -> None:
    session = fake_session()
    client = RemotePolicy(served.url, execute_steps=5, image_size=64)
    try:
        steps = drive(client, session, REACH)
        hand = session.observe().robot_state[7:10]
        cube = session.observe().perception["cube_1"].position
        assert np.linalg.norm(hand - (cube + [0, 0, 0.10])) < 0.015
        assert steps > 5
        assert client.inferences == steps + 2  # one check, one per action (closed loop), one 'done'
    finally:
        client.close()
        session.close()


def test_out_of_competence_travels_back_before_acting(served: PolicyServer) -> None:
    session = fake_session()
    client = RemotePolicy(served.url, execute_steps=5, image_size=64)
    try:
        obs = session.observe(cameras=client.cameras, size=64)
        with pytest.raises(OutOfCompetence, match="'ghost_1' is not perceived"):
            client.check(Subtask("pick_place_on", "ghost_1", "plate_1"), obs)
        assert session.observe().step == 0
    finally:
        client.close()
        session.close()


def test_each_connection_gets_its_own_policy(served: PolicyServer) -> None:
    a, b = fake_session(), fake_session()
    ca = RemotePolicy(served.url, execute_steps=5, image_size=64)
    cb = RemotePolicy(served.url, execute_steps=5, image_size=64)
    try:
        b.step(np.array([1.0, 0, 0, 0, 0, 0, -1]))  # a different start for b
        assert drive(ca, a, REACH) > 0 and drive(cb, b, REACH) > 0
    finally:
        for c in (ca, cb):
            c.close()
        a.close()
        b.close()


def test_images_are_required_and_the_refusal_names_them(served: PolicyServer) -> None:
    session = fake_session()
    client = RemotePolicy(served.url, execute_steps=5, image_size=64)
    try:
        with pytest.raises(OutOfCompetence, match="needs camera images"):
            client.check(REACH, session.observe())
    finally:
        client.close()
        session.close()


def test_openpi_own_client_talks_to_our_server(served: PolicyServer) -> None:
    from openpi_client.websocket_client_policy import WebsocketClientPolicy

    session = fake_session()
    client = WebsocketClientPolicy(served.url)
    obs = session.observe()
    request: dict[str, Any] = {
        "observation/state": openpi_state(obs.robot_state),
        "prompt": REACH.instruction,
        "roboharness/robot_state": obs.robot_state,
        "roboharness/perception": {n: np.concatenate([p.position, p.quaternion]) for n, p in obs.perception.items()},
        "roboharness/subtask": {"skill": REACH.skill, "obj": REACH.obj, "target": REACH.target},
        "roboharness/reset": True,
    }
    reply = client.infer(request)
    assert client.get_server_metadata()["roboharness"]["protocol"] == 1
    assert reply["actions"].shape == (1, 7)
    # A plain openpi request (no roboharness keys) is an error, reported openpi's way (text).
    with pytest.raises(RuntimeError, match="roboharness"):
        client.infer({"observation/state": np.zeros(8, np.float32), "prompt": "x"})
    session.close()


class ChunkServerPolicy:
    """Stands in for a pi0.5 server: only images + state + prompt in, (10, 7) chunks out."""

    def __init__(self) -> None:
        self.requests: list[dict[str, Any]] = []

    def __call__(self, req: dict[str, Any]) -> dict[str, Any]:
        self.requests.append(req)
        assert set(req) == {"observation/image", "observation/wrist_image", "observation/state", "prompt"}
        chunk = np.zeros((10, 7))
        chunk[:, 0] = np.arange(10) / 10.0  # distinguishable actions
        chunk[:, 6] = 1.5  # out of range: the client clips
        return {"actions": chunk}


def test_pi05_style_server_chunks_are_executed_five_at_a_time() -> None:
    endpoint = ChunkServerPolicy()
    server = PolicyServer(lambda: endpoint, {"policy": "pi05_stand_in"}, port=0).start()
    session = fake_session()
    client = RemotePolicy(server.url, execute_steps=5, image_size=224)
    try:
        obs = session.observe(cameras=client.cameras, size=64)
        client.check(REACH, obs)
        client.reset(REACH, obs)
        actions = [client.act(obs) for _ in range(12)]
        assert client.inferences == 3 and len(endpoint.requests) == 3
        assert [round(float(a[0]), 1) for a in actions[:6]] == [0.0, 0.1, 0.2, 0.3, 0.4, 0.0]
        assert all(a[6] == 1.0 for a in actions)
        req = endpoint.requests[0]
        assert req["observation/image"].shape == (224, 224, 3) and req["observation/image"].dtype == np.uint8
        assert req["observation/state"].shape == (8,) and req["prompt"] == REACH.instruction
    finally:
        client.close()
        server.shutdown()
        session.close()


def _dead_url() -> str:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return f"ws://127.0.0.1:{s.getsockname()[1]}"


def test_an_unreachable_server_is_unavailable_not_out_of_competence() -> None:
    client = RemotePolicy(_dead_url(), execute_steps=5, image_size=64, connect_timeout_s=2.0)
    with pytest.raises(PolicyUnavailable) as err:
        client.connect()
    assert err.value.details["reason"] == "endpoint_unreachable" and err.value.code == "policy_unavailable"
    assert not isinstance(err.value, OutOfCompetence) and "unavailable" in err.value.message


def test_the_runner_reports_an_unreachable_remote_policy_as_unavailable() -> None:
    from policies.runner import run_policy

    session = fake_session()
    client = RemotePolicy(_dead_url(), execute_steps=5, image_size=64, connect_timeout_s=2.0, name="pi05_libero")
    try:
        rollout = run_policy(session, client, REACH, max_steps=20, record=False)
    finally:
        session.close()
    assert (rollout.success, rollout.steps, rollout.failure_reason) == (False, 0, "unavailable")
    assert "pi05_libero is unavailable" in rollout.message


def test_a_server_that_goes_away_mid_run_makes_the_policy_unavailable(served: PolicyServer) -> None:
    from policies.runner import run_policy

    server = local_policy_server("reach_above", port=0).start()
    session = fake_session()
    client = RemotePolicy(server.url, cameras=(), execute_steps=1, image_size=64, connect_timeout_s=2.0,
                          recv_timeout_s=2.0)
    stepped = {"n": 0}
    real_act = client.act

    def act_then_lose_the_server(obs: Observation) -> np.ndarray | None:
        stepped["n"] += 1
        if stepped["n"] == 3:
            server.shutdown()
        return real_act(obs)

    client.act = act_then_lose_the_server  # type: ignore[method-assign]
    try:
        rollout = run_policy(session, client, REACH, max_steps=50, record=False)
    finally:
        client.close()
        session.close()
    assert rollout.failure_reason == "unavailable" and rollout.steps == 2, (rollout.failure_reason, rollout.steps)


def test_a_server_error_comes_back_as_text_and_closes() -> None:
    def broken(req: dict[str, Any]) -> dict[str, Any]:
        raise ValueError("model exploded")

    server = PolicyServer(lambda: broken, {"policy": "broken"}, port=0).start()
    session = fake_session()
    client = RemotePolicy(server.url, execute_steps=5, image_size=64)
    try:
        obs = session.observe(cameras=client.cameras, size=64)
        client.reset(REACH, obs)
        with pytest.raises(RuntimeError, match="model exploded"):
            client.act(obs)
    finally:
        client.close()
        server.shutdown()
        session.close()


def test_non_loopback_needs_a_token_and_the_token_is_checked() -> None:
    with pytest.raises(InvalidInput, match="ROBOHARNESS_TOKEN"):
        PolicyServer(lambda: (lambda r: r), {}, host="0.0.0.0", port=0)
    server = PolicyServer(lambda: ChunkServerPolicy(), {"policy": "x"}, port=0, token="s3cret").start()
    try:
        with pytest.raises(PolicyUnavailable, match="refused") as err:
            RemotePolicy(server.url, execute_steps=5, image_size=64, connect_timeout_s=2.0).connect()
        assert err.value.details["reason"] == "endpoint_refused"
        ok = RemotePolicy(server.url, execute_steps=5, image_size=64, api_key="s3cret")
        assert ok.connect() == {"policy": "x"}
        ok.close()
    finally:
        server.shutdown()


def test_the_health_check_answers() -> None:
    import urllib.request

    server = PolicyServer(lambda: ChunkServerPolicy(), {}, port=0).start()
    try:
        with urllib.request.urlopen(f"http://127.0.0.1:{server.port}/healthz", timeout=5) as r:
            assert r.status == 200
    finally:
        server.shutdown()


def test_the_default_client_takes_its_endpoint_from_the_card() -> None:
    client = RemotePolicy()
    assert client.url == "ws://127.0.0.1:8000" and client.execute_steps == 5 and client.image_size == 224
    assert client.name == "pi05_libero"


def test_openpi_state_uses_the_hand_frame() -> None:
    state = np.zeros(16)
    state[10:14] = [0.70710678, 0.70710678, 0.0, 0.0]  # grip site, top-down at the default start
    out = openpi_state(state)
    assert out.shape == (8,)
    # LIBERO's robot0_eef_quat at that pose is ~(1, 0, 0, 0): axis-angle ≈ (pi, 0, 0)
    assert np.allclose(np.abs(out[3:6]), [np.pi, 0, 0], atol=1e-6)


def test_openpi_image_mirrors_and_pads() -> None:
    img = np.zeros((64, 32, 3), np.uint8)
    img[:, 0] = 255  # left column
    out = openpi_image(img, 224)
    assert out.shape == (224, 224, 3)
    assert out[112, 167].max() == 255 and out[112, 56].max() == 0  # now on the right, padded left/right


def test_endpoint_rebuilds_the_observation() -> None:
    req = {"roboharness/robot_state": np.arange(16.0),
           "roboharness/perception": {"a_1": np.arange(7.0)},
           "roboharness/articulation": {"j": 0.5}, "roboharness/step": 3,
           "observation/image": np.zeros((8, 8, 3), np.uint8)}
    obs = LocalPolicyEndpoint.observation(req)
    assert isinstance(obs.perception["a_1"], ObjectPose) and obs.step == 3
    assert obs.articulation == {"j": 0.5} and obs.images["agentview"].shape == (8, 8, 3)


def test_roboharness_serve_policy_command_serves_tamp() -> None:
    """The CLI entry point in a subprocess: it binds, announces itself, and answers with its card."""
    import os
    import selectors
    import subprocess
    import sys

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    proc = subprocess.Popen([sys.executable, "-m", "cli.main", "serve-policy", "tamp", "--port", str(port)],
                            stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True,
                            env=dict(os.environ, PYTHONUNBUFFERED="1"))
    try:
        sel = selectors.DefaultSelector()
        assert proc.stdout is not None
        sel.register(proc.stdout, selectors.EVENT_READ)
        assert sel.select(timeout=60), "serve-policy did not start within 60 s"
        line = proc.stdout.readline()
        assert f"ws://127.0.0.1:{port}" in line
        client = RemotePolicy(f"ws://127.0.0.1:{port}", cameras=(), execute_steps=1, image_size=224)
        meta = client.connect()
        assert meta["roboharness"]["policy"] == "tamp" and meta["roboharness"]["card"]["type"] == "tamp"
        client.close()
    finally:
        proc.terminate()
        proc.wait(timeout=30)


@pytest.mark.sim
def test_served_tamp_drives_a_libero_session_through_the_runner(fresh) -> None:  # type: ignore[no-untyped-def]
    """serve-policy's server + RemotePolicy + the real runner + LIBERO: the bowl ends on the plate."""
    from policies.runner import run_policy

    server = local_policy_server("tamp", port=0).start()
    client = RemotePolicy(server.url, cameras=(), execute_steps=1, image_size=224, name="tamp_remote")
    try:
        subtask = Subtask("pick_place_on", "akita_black_bowl_1", "plate_1", "put the bowl on the plate")
        rollout = run_policy(fresh, client, subtask, max_steps=400, record=False)
        assert rollout.success, (rollout.failure_reason, rollout.message)
        refusal = run_policy(fresh, client, Subtask("turn_on", "flat_stove_1"), max_steps=10, record=False)
        assert refusal.failure_reason == "out_of_competence" and refusal.steps == 0
        assert "cannot express 'turn_on'" in refusal.message
    finally:
        client.close()
        server.shutdown()
