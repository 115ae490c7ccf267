"""Serve a policy over openpi's websocket protocol: ``roboharness serve-policy NAME``.

The server speaks exactly what ``openpi_client.WebsocketClientPolicy`` expects: on connect it sends
its metadata (msgpack); then, per message, it unpacks a msgpack-numpy request, answers with a dict
holding ``"actions"`` (H, 7), and on an exception sends the traceback as text and closes the
connection (openpi's convention). ``GET /healthz`` answers 200.

:class:`PolicyServer` is the generic part (any ``infer(request) -> reply`` per connection);
:class:`LocalPolicyEndpoint` adapts a local RoboHarness policy (the Policy port) to ``infer``: it
rebuilds the Observation and the Subtask from the ``roboharness/*`` keys that
``policies.remote.RemotePolicy`` sends to a server announcing ``{"roboharness": {"protocol": 1}}``,
runs ``check`` / ``reset`` / ``act``, and returns one action per request (a closed-loop policy has
no chunk), an empty chunk with ``done`` when the policy finishes, or ``out_of_competence``.

Loopback by default; any other address needs ``ROBOHARNESS_TOKEN`` and then every client must
send ``Authorization: Api-Key <token>`` (the header openpi's client sends).
"""

from __future__ import annotations

import hmac
import http
import ipaddress
import logging
import os
import threading
import time
import traceback
from collections.abc import Callable
from typing import Any

import numpy as np

from core.errors import InvalidInput, OutOfCompetence, UnknownPolicy
from policies.registry import list_policies, load_policy
from sim.subtasks import Subtask
from sim.types import ObjectPose, Observation

PROTOCOL = 1
Infer = Callable[[dict[str, Any]], dict[str, Any]]
log = logging.getLogger(__name__)


def _is_loopback(host: str) -> bool:
    if host == "localhost":
        return True
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return False


class LocalPolicyEndpoint:
    """One client's view of a local policy: requests in, openpi-style replies out."""

    def __init__(self, policy: Any):
        self.policy = policy
        self._subtask: Subtask | None = None

    @staticmethod
    def observation(req: dict[str, Any]) -> Observation:
        if "roboharness/robot_state" not in req:
            raise InvalidInput("this server runs a RoboHarness policy: requests need the roboharness/* keys "
                               "(robot_state, perception, articulation, subtask) that RemotePolicy sends",
                               field="roboharness/robot_state")
        perception = {}
        for name, arr in dict(req.get("roboharness/perception", {})).items():
            a = np.asarray(arr, float)
            perception[str(name)] = ObjectPose(str(name), a[:3].copy(), a[3:7].copy())
        images = {}
        for cam, key in (("agentview", "observation/image"), ("wrist", "observation/wrist_image")):
            if key in req:  # undo the client's openpi mirroring: the local policy sees upright images
                images[cam] = np.ascontiguousarray(np.asarray(req[key])[:, ::-1])
        return Observation(step=int(req.get("roboharness/step", 0)),
                           robot_state=np.asarray(req["roboharness/robot_state"], float).copy(),
                           perception=perception, images=images,
                           articulation={str(k): float(v)
                                         for k, v in dict(req.get("roboharness/articulation", {})).items()})

    @staticmethod
    def subtask(req: dict[str, Any]) -> Subtask:
        d = dict(req.get("roboharness/subtask") or {})
        if not d:
            raise InvalidInput("request has no roboharness/subtask", field="roboharness/subtask")
        return Subtask(str(d.get("skill", "")), str(d.get("obj", "")), d.get("target"),
                       str(d.get("instruction", "") or req.get("prompt", "")))

    def __call__(self, req: dict[str, Any]) -> dict[str, Any]:
        obs = self.observation(req)
        subtask = self.subtask(req)
        empty = np.zeros((0, 7))
        try:
            if req.get("roboharness/check"):
                self.policy.check(subtask, obs)
                return {"actions": empty, "ok": True}
            if req.get("roboharness/reset") or subtask != self._subtask:
                self.policy.reset(subtask, obs)
                self._subtask = subtask
            action = self.policy.act(obs)
        except OutOfCompetence as exc:
            return {"actions": empty, "out_of_competence": exc.message}
        if action is None:
            return {"actions": empty, "done": True}
        return {"actions": np.asarray(action, np.float64).reshape(1, -1)}


class PolicyServer:
    """A websocket server with openpi's wire format; ``endpoint_factory`` is called per connection."""

    def __init__(self, endpoint_factory: Callable[[], Infer], metadata: dict[str, Any], host: str = "127.0.0.1",
                 port: int = 8000, token: str | None = None):
        if not _is_loopback(host) and not token:
            raise InvalidInput(f"serving on {host!r} (not loopback) needs a token: set ROBOHARNESS_TOKEN",
                               field="host")
        self._factory = endpoint_factory
        self._metadata = metadata
        self._token = token
        self.host = host
        self._server: Any = None
        self._thread: threading.Thread | None = None
        self._requested_port = port

    @property
    def port(self) -> int:
        assert self._server is not None, "start() the server first"
        return int(self._server.socket.getsockname()[1])

    @property
    def url(self) -> str:
        return f"ws://{self.host}:{self.port}"

    def _process_request(self, connection: Any, request: Any) -> Any:
        if request.path == "/healthz":
            return connection.respond(http.HTTPStatus.OK, "OK\n")
        if self._token:
            sent = request.headers.get("Authorization", "")
            if not hmac.compare_digest(sent, f"Api-Key {self._token}"):
                return connection.respond(http.HTTPStatus.UNAUTHORIZED, "missing or wrong Api-Key\n")
        return None

    def _handle(self, ws: Any) -> None:
        from openpi_client import msgpack_numpy

        packer = msgpack_numpy.Packer()
        ws.send(packer.pack(self._metadata))
        endpoint = self._factory()
        from websockets.exceptions import ConnectionClosed

        while True:
            try:
                message = ws.recv()
            except ConnectionClosed:
                return
            try:
                t0 = time.monotonic()
                reply = endpoint(msgpack_numpy.unpackb(message))
                reply = dict(reply)
                reply["server_timing"] = {"infer_ms": (time.monotonic() - t0) * 1000.0}
                ws.send(packer.pack(reply))
            except ConnectionClosed:
                return
            except Exception:
                ws.send(traceback.format_exc())
                ws.close(1011, "internal error, see the message before this close")  # openpi does the same
                return

    def start(self) -> PolicyServer:
        """Bind and serve in a background thread (tests, embedding). ``port=0`` picks a free port."""
        import websockets.sync.server

        self._server = websockets.sync.server.serve(self._handle, self.host, self._requested_port,
                                                    compression=None, max_size=None,
                                                    process_request=self._process_request)
        self._thread = threading.Thread(target=self._server.serve_forever, name="policy-server", daemon=True)
        self._thread.start()
        return self

    def shutdown(self, timeout_s: float = 5.0) -> None:
        if self._server is not None:
            self._server.shutdown()
        if self._thread is not None:
            self._thread.join(timeout_s)
        self._server = None
        self._thread = None

    def __enter__(self) -> PolicyServer:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.shutdown()


def local_policy_server(name: str, host: str = "127.0.0.1", port: int = 8000,
                        token: str | None = None) -> PolicyServer:
    """A server for the registered policy ``name``: each connection gets a fresh policy instance."""

    if name not in list_policies():

        raise UnknownPolicy(name, list_policies(), field="name")
    meta: dict[str, Any] = {"roboharness": {"protocol": PROTOCOL, "policy": name}}
    try:
        from policies.cards import CardRepository

        card = CardRepository().get(name)
        meta["roboharness"]["card"] = {"name": card.name, "type": card.type, "version": card.version,
                                       "summary": card.summary, "skills": list(card.capabilities.skills)}
    except Exception:  # a policy without a card is still servable
        pass
    return PolicyServer(lambda: LocalPolicyEndpoint(load_policy(name)), meta, host, port, token)


def serve_policy(name: str, host: str = "127.0.0.1", port: int = 8000) -> int:
    """Serve a registered local policy until interrupted (``roboharness serve-policy NAME``)."""
    server = local_policy_server(name, host, port, token=os.environ.get("ROBOHARNESS_TOKEN") or None).start()
    print(f"serving policy {name!r} over the openpi websocket protocol at {server.url} (Ctrl-C stops)", flush=True)
    try:
        assert server._thread is not None
        while server._thread.is_alive():
            server._thread.join(0.5)
    except KeyboardInterrupt:
        pass
    finally:
        server.shutdown()
    return 0
