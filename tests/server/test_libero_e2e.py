"""One real LIBERO episode through a real MCP client session: MuJoCo physics, BDDL goal, rendered frame."""

from __future__ import annotations

import base64
import io

import anyio
import numpy as np
import pytest
from mcp import Client

from tests.server.helpers import build_test_mcp

pytestmark = pytest.mark.sim


def test_libero_session_over_mcp(tmp_path):
    server = build_test_mcp(tmp_path)

    async def main() -> None:
        async with Client(server) as client:
            tasks = await client.call_tool("list_tasks", {"suite": "libero_goal"})
            assert tasks.structured_content["total"] == 10
            name = tasks.structured_content["tasks"][0]["name"]
            with anyio.fail_after(240):
                started = await client.call_tool("start_session", {"suite": "libero_goal", "task": name, "seed": 0})
            assert not started.is_error, started.content
            s = started.structured_content
            assert s["task"] == name and len(s["objects"]) > 3
            obs = await client.call_tool("get_observation", {"session_id": s["session_id"], "cameras": ["agentview"],
                                                             "image_size": 96})
            assert not obs.is_error, obs.content
            o = obs.structured_content
            assert len(o["robot_state"]["joint_pos"]) == 7 and o["robot_state"]["eef_pos"][2] > 0.9
            frame = await client.read_resource(o["images"][0]["resource"]["uri"])
            from PIL import Image

            img = np.asarray(Image.open(io.BytesIO(base64.b64decode(frame.contents[0].blob))))
            assert img.shape == (96, 96, 3) and img.std() > 10  # a rendered scene, not a blank frame
            seen: list[float] = []

            async def progress(p: float, t: float | None, m: str | None) -> None:
                seen.append(p)

            held = await client.call_tool("hold_position", {"session_id": s["session_id"], "steps": 20},
                                          progress_callback=progress)
            assert held.structured_content["steps_taken"] == 20 and seen[-1] == 20
            goal = await client.call_tool("get_goal_status", {"session_id": s["session_id"]})
            assert goal.structured_content["success"] is False  # nothing was done: LIBERO's own check says no
            ended = await client.call_tool("end_session", {"session_id": s["session_id"]})
            assert not ended.is_error

    try:
        anyio.run(main)
    finally:
        server.context.service("sessions").close_all()
