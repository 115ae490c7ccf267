"""Replay a trace: re-issue every recorded tool call, in order, through a fresh MCP session.

The simulator is seeded and the policies are deterministic, so the replayed episode must reproduce
the recorded one: the same session instruction, the same subtask outcomes and steps, the same score
(the evaluator's, recorded in the trace's meta and read again before the session ends). Session and
bridge ids differ between runs and are mapped from the recorded ones.
A Memory Bridge is built from the memory bank as it is at replay time; an episode with bridges
replays exactly when the bank is the one it was recorded with (copy $ROBOHARNESS_HOME along).
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import anyio

from agent.client import HarnessClient, ToolCallError, Trace, connect
from server.main import build_mcp

# What must agree between the recorded and the replayed call, per tool.
COMPARED = {
    "start_session": ("instruction", "task", "seed"),
    "run_policy": ("success", "steps", "failure_reason", "predicate"),
    "execute_bridge": ("steps", "reached"),
    "get_goal_status": ("success", "progress"),
}

# Reads of the memory: evidence for decisions, not part of the episode. The memory grows with every
# rollout (the recorded episode's own included), so their answers — and whether there was anything to
# answer from — may differ at replay; the calls are still re-issued, and a difference is reported
# under ``memory_differences``, not as a failure to reproduce.
MEMORY_READS = frozenset({"check_visual_context", "check_input_quality", "check_state_compatibility", "score_state",
                          "check_semantic_context", "policy_statistics", "retrieve_memory",
                          "get_trajectory_window", "report_persistent_failure"})


def _substitute(value: Any, ids: dict[str, str]) -> Any:
    if isinstance(value, str):
        return ids.get(value, value)
    if isinstance(value, dict):
        return {k: _substitute(v, ids) for k, v in value.items()}
    if isinstance(value, list):
        return [_substitute(v, ids) for v in value]
    return value


async def replay_async(trace_path: Path, transport: str = "memory", url: str | None = None) -> dict[str, Any]:
    recorded = json.loads(Path(trace_path).read_text())
    ids: dict[str, str] = {}
    mismatches: list[dict[str, Any]] = []
    memory_differences: list[dict[str, Any]] = []
    compared = 0
    server = build_mcp() if transport == "memory" else None
    recorded_score = (recorded.get("meta") or {}).get("score")
    async with connect(transport, url=url, server=server, env={"ROBOHARNESS_EVALUATION": "1"}) as mcp:
        client = HarnessClient(mcp, Trace(seed=recorded.get("seed", 0), meta={"replay_of": str(trace_path)}))
        for call in recorded["calls"]:
            args = _substitute(call["arguments"], ids)
            if call["tool"] == "end_session" and recorded_score and args.get("session_id") in ids.values():
                now = await _score(client, server, str(args["session_id"]))  # the evaluator's, before the end
                for key in ("success", "progress"):
                    compared += 1
                    if now.get(key) != recorded_score.get(key):
                        mismatches.append({"index": call["index"], "tool": "score", "field": key,
                                           "recorded": recorded_score.get(key), "replayed": now.get(key)})
            try:
                result: dict[str, Any] | None = await client.call(call["tool"], args, note="replay")
                error = None
            except ToolCallError as exc:
                result, error = None, exc.envelope
            old = call.get("result") or {}
            for key in ("session_id", "bridge_id"):
                if result and key in result and key in old:
                    ids[str(old[key])] = str(result[key])
            if (call.get("error") is None) != (error is None):
                diff = {"index": call["index"], "tool": call["tool"], "recorded_error": call.get("error"),
                        "replayed_error": error}
                (memory_differences if call["tool"] in MEMORY_READS else mismatches).append(diff)
                continue
            for key in COMPARED.get(call["tool"], ()):
                compared += 1
                if result is not None and old.get(key) != result.get(key):
                    mismatches.append({"index": call["index"], "tool": call["tool"], "field": key,
                                       "recorded": old.get(key), "replayed": result.get(key)})
    return {"calls": len(recorded["calls"]), "fields_compared": compared, "mismatches": mismatches,
            "memory_differences": memory_differences, "reproduced": not mismatches}


async def _score(client: HarnessClient, server: Any, session_id: str) -> dict[str, Any]:
    """The episode's score as the evaluator reads it: from the in-process server, else from the spawned
    one (started for evaluation, so it serves get_goal_status)."""
    if server is not None:
        with server.context.service("sessions").use(session_id, "evaluation") as live:
            g = live.sim.goal_status()
        return {"success": bool(g.success), "progress": float(g.progress)}
    return await client.call("get_goal_status", {"session_id": session_id}, note="replay: the evaluator's score")


def replay(trace_path: Path, transport: str = "memory", url: str | None = None) -> dict[str, Any]:
    async def main() -> dict[str, Any]:
        return await replay_async(trace_path, transport, url)

    return anyio.run(main)


def replay_main(trace: str, transport: str = "memory") -> int:
    out = replay(Path(trace), transport)
    print(f"replayed {out['calls']} calls; {out['fields_compared']} outcome fields compared")
    for m in out["memory_differences"]:
        print(f"  memory read differs at call {m['index']} ({m['tool']}): the memory changed since the recording")
    for m in out["mismatches"]:
        print(f"  mismatch at call {m['index']} ({m['tool']}): {json.dumps(m, default=str)}")
    print("REPRODUCED" if out["reproduced"] else "NOT REPRODUCED")
    return 0 if out["reproduced"] else 1
