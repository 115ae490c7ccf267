"""``RemotePolicy``: a client of a policy served over openpi's websocket protocol (e.g. pi0.5 LIBERO).

The wire format is openpi's (``openpi_client``): the server sends its metadata (msgpack) on
connect; every request is a msgpack-numpy dict and every answer a dict with ``"actions"`` of shape
(H, 7). The request carries what openpi's LIBERO example sends:

    observation/image        (224, 224, 3) uint8  agentview, as LIBERO renders it turned 180°
    observation/wrist_image  (224, 224, 3) uint8  wrist camera, same treatment
    observation/state        (8,) float           eef position, eef axis-angle (hand frame), 2 fingers
    prompt                   str                  the subtask's instruction

so a real pi0.5 LIBERO server plugs in unchanged. When the server is a RoboHarness one
(``policies.remote_server``, metadata ``{"roboharness": {...}}``), the request also carries the
robot state, perception, articulation and the subtask under ``roboharness/...`` keys, and the
server can refuse (out of competence) or finish (empty chunk) — that is how any local policy is
served and how this client is tested here against a real server.

A server that cannot be reached, refuses the connection or stops answering raises
``PolicyUnavailable`` (runner outcome ``unavailable``), never ``OutOfCompetence``: an absent server
says nothing about what the policy can do, so the agent routes around it without learning a
capability boundary from it.

Action chunking: the first ``execute_steps`` actions of each chunk are executed open-loop, then the
policy asks again. Actions are LIBERO's OSC_POSE deltas already (gripper −1 open, +1 close); the
client only clips them to [−1, 1].
"""

from __future__ import annotations

import os
from collections import deque
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from core.errors import InvalidInput, OutOfCompetence, PolicyUnavailable
from policies.cards import CardRepository
from policies.port import Policy
from sim.subtasks import Subtask
from sim.types import ROBOT_STATE_LAYOUT, Observation

PROTOCOL = 1
CAMERAS = ("agentview", "wrist")
_SITE_TO_HAND = Rotation.from_rotvec([0.0, 0.0, np.pi / 2])  # measured: hand body = grip site · Rz(90°)


def openpi_image(upright: np.ndarray, size: int) -> np.ndarray:
    """An upright render → the image openpi's LIBERO models were trained on.

    LIBERO's raw camera images are upside down (OpenGL rows); openpi's example rotates them by 180°,
    which from an upright image is a left-right mirror. Then resize with padding, uint8.
    """
    from openpi_client import image_tools

    img = np.ascontiguousarray(np.asarray(upright)[:, ::-1])
    return image_tools.convert_to_uint8(image_tools.resize_with_pad(img, size, size))


def openpi_state(robot_state: np.ndarray) -> np.ndarray:
    """8-d LIBERO state of openpi: eef position, axis-angle of the *hand body* (LIBERO's
    robot0_eef_quat, 90° about z from the grip site our state carries), 2 finger positions."""
    a, b = ROBOT_STATE_LAYOUT["eef_pos"]
    c, d = ROBOT_STATE_LAYOUT["eef_quat"]
    g0, g1 = ROBOT_STATE_LAYOUT["gripper"]
    hand = Rotation.from_quat(robot_state[c:d]) * _SITE_TO_HAND
    return np.concatenate([robot_state[a:b], hand.as_rotvec(), robot_state[g0:g1]]).astype(np.float32)


def perception_array(obs: Observation) -> dict[str, np.ndarray]:
    return {n: np.concatenate([p.position, p.quaternion]).astype(np.float64) for n, p in obs.perception.items()}


class RemotePolicy(Policy):
    """The Policy port over a websocket connection to an openpi-protocol server."""

    name = "remote"  # the card's name, when it is built from a card

    def __init__(self, url: str | None = None, *, card: str = "pi05_libero", execute_steps: int | None = None,
                 image_size: int | None = None, api_key: str | None = None, connect_timeout_s: float = 10.0,
                 recv_timeout_s: float = 60.0, name: str | None = None,
                 cameras: tuple[str, ...] | None = None):
        spec = None
        if url is None or execute_steps is None or image_size is None:

            spec = CardRepository().get(card)
        if url is None:
            assert spec is not None
            if spec.endpoint is None:
                raise InvalidInput(f"card {card!r} has no endpoint; pass url=", field="url")
            url = spec.endpoint.url
            if api_key is None and spec.endpoint.api_key_env:
                api_key = os.environ.get(spec.endpoint.api_key_env)
        if not url.startswith(("ws://", "wss://")):
            raise InvalidInput(f"remote policy url must start with ws:// or wss://, got {url!r}", field="url")
        self.url = url
        self.name = name or (spec.name if spec else "remote")
        chunking = spec.interface.action_chunking if spec else None
        self.execute_steps = execute_steps or (chunking.execute_steps if chunking else 5)
        self.image_size = image_size or ((spec.interface.image_size or 224) if spec else 224)
        # What a runner must render for this policy (observe(cameras=...)); () for a served local
        # policy that plans from perception and needs no pixels.
        self.cameras = CAMERAS if cameras is None else tuple(cameras)
        unknown = set(self.cameras) - set(CAMERAS)
        if unknown:
            raise InvalidInput(f"cameras must be among {CAMERAS}; got {sorted(unknown)}", field="cameras")
        self._api_key = api_key
        self._connect_timeout = connect_timeout_s
        self._recv_timeout = recv_timeout_s
        self._ws: Any = None
        self.server_metadata: dict[str, Any] = {}
        self._queue: deque[np.ndarray] = deque()
        self._subtask: Subtask | None = None
        self._fresh = False
        self.inferences = 0

    # ---- connection -------------------------------------------------------------------------------
    def connect(self) -> dict[str, Any]:
        """Open the websocket (bounded wait) and read the server's metadata."""
        if self._ws is not None:
            return self.server_metadata
        import websockets.sync.client
        from openpi_client import msgpack_numpy

        headers = {"Authorization": f"Api-Key {self._api_key}"} if self._api_key else None
        try:
            ws = websockets.sync.client.connect(self.url, compression=None, max_size=None,
                                                additional_headers=headers, open_timeout=self._connect_timeout,
                                                legacy=True)  # one connection held across calls
            self.server_metadata = msgpack_numpy.unpackb(ws.recv(timeout=self._connect_timeout))
        except (OSError, TimeoutError) as exc:
            raise PolicyUnavailable(f"{self.name} is unavailable: its server at {self.url} is unreachable ({exc})",
                                    details={"reason": "endpoint_unreachable", "url": self.url}) from None
        except Exception as exc:  # websockets' handshake errors (InvalidStatus, InvalidURI, ...)
            raise PolicyUnavailable(f"{self.name} is unavailable: its server at {self.url} refused the "
                                    f"connection ({exc})",
                                    details={"reason": "endpoint_refused", "url": self.url}) from None
        self._ws = ws
        return self.server_metadata

    def close(self) -> None:
        if self._ws is not None:
            try:
                self._ws.close()
            finally:
                self._ws = None

    def __del__(self) -> None:  # a dropped policy must not leave a socket open
        try:
            self.close()
        except Exception:
            pass

    @property
    def speaks_roboharness(self) -> bool:
        meta = self.server_metadata.get("roboharness") if isinstance(self.server_metadata, dict) else None
        return isinstance(meta, dict) and meta.get("protocol") == PROTOCOL

    def _infer(self, request: dict[str, Any]) -> dict[str, Any]:
        from openpi_client import msgpack_numpy

        self.connect()
        try:
            self._ws.send(msgpack_numpy.packb(request))
            reply = self._ws.recv(timeout=self._recv_timeout)
        except TimeoutError:
            self.close()
            raise PolicyUnavailable(f"{self.name} is unavailable: its server at {self.url} did not answer within "
                                    f"{self._recv_timeout} s", details={"reason": "endpoint_timeout", "url": self.url}
                                    ) from None
        except Exception as exc:
            self.close()
            raise PolicyUnavailable(f"{self.name} is unavailable: the connection to {self.url} failed ({exc})",
                                    details={"reason": "endpoint_error", "url": self.url}) from None
        if isinstance(reply, str):  # openpi servers send the traceback as text on an error
            self.close()
            raise RuntimeError(f"error in the remote policy server:\n{reply}")
        self.inferences += 1
        return msgpack_numpy.unpackb(reply)

    # ---- the request ------------------------------------------------------------------------------
    def element(self, obs: Observation, *, check: bool = False) -> dict[str, Any]:
        """The request for one observation, openpi's LIBERO keys first."""
        missing = [c for c in self.cameras if c not in obs.images]
        if missing:
            raise OutOfCompetence(
                f"{self.name} needs camera images {', '.join(self.cameras)}; the observation has "
                f"{', '.join(obs.images) or 'none'} (observe with cameras={self.cameras})",
                details={"reason": "missing_images", "missing": missing})
        if not self.cameras and not self.speaks_roboharness:
            raise OutOfCompetence(f"{self.name}: an openpi policy server needs camera images; "
                                  "this client was built with cameras=()", details={"reason": "missing_images"})
        assert self._subtask is not None
        prompt = self._subtask.instruction or self._subtask.predicate
        out: dict[str, Any] = {
            "observation/state": openpi_state(np.asarray(obs.robot_state, float)),
            "prompt": prompt,
        }
        for camera, key in (("agentview", "observation/image"), ("wrist", "observation/wrist_image")):
            if camera in self.cameras:
                out[key] = openpi_image(obs.images[camera], self.image_size)
        if self.speaks_roboharness:
            out.update({
                "roboharness/robot_state": np.asarray(obs.robot_state, np.float64),
                "roboharness/perception": perception_array(obs),
                "roboharness/articulation": {k: float(v) for k, v in obs.articulation.items()},
                "roboharness/step": int(obs.step),
                "roboharness/subtask": {k: v for k, v in self._subtask.to_dict().items() if v is not None},
                "roboharness/reset": bool(self._fresh),
                "roboharness/check": check,
            })
        return out

    # ---- the port ---------------------------------------------------------------------------------
    def check(self, subtask: Subtask, obs: Observation) -> None:
        self._subtask = subtask
        self.connect()
        request = self.element(obs, check=True)
        if self.speaks_roboharness:
            reply = self._infer(request)
            if reply.get("out_of_competence"):
                raise OutOfCompetence(f"{self.name} (remote): {reply['out_of_competence']}",
                                      details={"reason": "remote_out_of_competence"})

    def reset(self, subtask: Subtask, obs: Observation) -> None:
        self._subtask = subtask
        self._queue.clear()
        self._fresh = True
        self.connect()

    def act(self, obs: Observation) -> np.ndarray | None:
        if self._subtask is None:
            raise RuntimeError("reset() the remote policy before act()")
        if not self._queue:
            reply = self._infer(self.element(obs))
            self._fresh = False
            if reply.get("out_of_competence"):
                raise OutOfCompetence(f"{self.name} (remote): {reply['out_of_competence']}",
                                      details={"reason": "remote_out_of_competence"})
            actions = np.asarray(reply.get("actions", np.zeros((0, 7))), dtype=np.float64)
            if actions.ndim == 1:
                actions = actions[None, :]
            if actions.size == 0 or reply.get("done"):
                return None
            if actions.shape[1] < 7:
                raise RuntimeError(f"remote policy sent actions of shape {actions.shape}; expected (H, 7)")
            for a in actions[: self.execute_steps]:
                self._queue.append(np.clip(a[:7], -1.0, 1.0))
        return self._queue.popleft()
