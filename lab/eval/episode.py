"""Run one scripted-agent episode over a real MCP client session; save its trace and report.

Used by `roboharness demo`, the evaluation runner and the end-to-end tests. Each call builds its own
server (in-process, stdio or HTTP transport) so episodes are independent and reproducible by seed. The
agent's server offers no goal tool: the episode is scored here, from the server's own session.
"""

from __future__ import annotations

import base64
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import anyio

from agent.client import HarnessClient, Trace, connect
from agent.scripted import AgentConfig, EpisodeReport, ScriptedAgent
from server.main import build_mcp


async def run_episode_async(suite: str, task: str, seed: int, *, init_state: int | None = None,
                            config: AgentConfig | None = None,
                            perturbation: dict[str, Any] | None = None, transport: str = "memory",
                            url: str | None = None, out_dir: Path | None = None, record_video: bool = False,
                            record_every: int | None = None,
                            log: Callable[[str], None] | None = None,
                            on_progress: Callable[[str, float, float | None, str | None], None] | None = None,
                            server: Any = None) -> EpisodeReport:
    config = config or AgentConfig()
    if transport == "memory" and server is None:
        server = build_mcp()
    trace = Trace(seed=seed, meta={"suite": suite, "task": task, "init_state": init_state, "perturbation": perturbation,
                                   "config": config.__dict__, "transport": transport})
    # a spawned server is this harness's own: started for evaluation, so the agent's report can carry the
    # score (get_goal_status, read once after the episode); in process, the score is read from the server
    async with connect(transport, url=url, server=server, env={"ROBOHARNESS_EVALUATION": "1"}) as mcp_client:
        client = HarnessClient(mcp_client, trace, on_progress=on_progress)
        agent = ScriptedAgent(client, config, log=log)
        report = await agent.run_episode(suite, task, seed, perturbation, record_video=record_video,
                                         init_state=init_state, record_every=record_every)
        if report.session_id is not None:
            if transport == "memory":
                score(report, server)
            trace.meta["score"] = {"success": report.success, "progress": report.progress}  # what a replay must reach
            ended = await client.call("end_session", {"session_id": report.session_id},
                                      note="free the simulator; collect the recording")
            if out_dir is not None and record_video and ended.get("video_uri"):
                report.artifacts["video"] = str(await _save_resource(client, ended["video_uri"],
                                                                     out_dir / "episode.mp4"))
    if out_dir is not None:
        out_dir.mkdir(parents=True, exist_ok=True)
        report.artifacts["trace"] = str(trace.save(out_dir / "trace.json"))
        (out_dir / "report.json").write_text(json.dumps(report.to_dict(), indent=1, default=str))
        (out_dir / "report.md").write_text(render_report(report))
        report.artifacts["report"] = str(out_dir / "report.md")
    return report


def score(report: EpisodeReport, server: Any) -> EpisodeReport:
    """The evaluator's view of the end state, read from the in-process server's session (not through a
    tool: the goal is hidden from the agent): success, progress and each goal predicate's truth."""
    with server.context.service("sessions").use(report.session_id, "evaluation") as live:
        status = live.sim.goal_status()
        report.goal_first_held_at = live.sim.goal_first_held_at
    report.success, report.progress = bool(status.success), float(status.progress)
    report.final_predicates = [{"predicate": p.predicate, "satisfied": bool(p.satisfied)} for p in status.predicates]
    return report


async def _save_resource(client: HarnessClient, uri: str, path: Path) -> Path:
    contents = await client.read_resource(uri)
    path.parent.mkdir(parents=True, exist_ok=True)
    blob = getattr(contents[0], "blob", None)
    if blob is not None:
        path.write_bytes(base64.b64decode(blob))
    else:
        path.write_text(getattr(contents[0], "text", ""))
    return path


def run_episode(suite: str, task: str, seed: int, **kw: Any) -> EpisodeReport:
    async def main() -> EpisodeReport:
        return await run_episode_async(suite, task, seed, **kw)

    return anyio.run(main)


def render_report(r: EpisodeReport) -> str:
    lines = [f"# Episode {r.suite}/{r.task} (seed {r.seed})", "", f"**Instruction:** {r.instruction}", "",
             f"**Result:** {'success' if r.success else 'failure'} — progress {r.progress or 0:.2f} "
             f"(from the simulator's goal predicates)", ""]
    unmet = [p["predicate"] for p in r.final_predicates if not p["satisfied"]]
    if unmet:
        lines += [
            f"**Not holding at the end:** {', '.join(unmet)} (the evaluator's check; the agent does not see it)",
            "",
        ]
    if r.error:
        lines += [f"**Planning error:** {r.error}", ""]
    lines += ["| # | subtask | policy | handoff / bridge | attempts | result |", "|---|---|---|---|---|---|"]
    prev = None
    rows = [(str(k), s) for k, s in enumerate(r.subtasks, 1)] + [(f"redo {k}", s) for k, s in enumerate(r.repairs, 1)]
    for k, s in rows:
        if s.bridge is None:
            handoff = "—" if prev in (None, s.policy) else "handoff, no bridge"
        elif s.bridge.get("built"):
            ex, tries = s.bridge.get("executed") or {}, s.bridge.get("tries", 1)
            handoff = (f"bridge to {s.policy}{'' if ex.get('reached', True) else ' (stopped short)'}"
                       f"{f', {tries} bridges' if tries > 1 else ''}")
        else:
            handoff = f"handoff ({s.bridge.get('reason', 'no bridge')})"
        tried = ", ".join(f"{a['policy']}:"
                          f"{'ok' if a.get('success') else a.get('failure_reason') or a.get('error') or 'fail'}"
                          for a in s.attempts)
        lines.append(f"| {k} | {s.instruction} | {s.policy or '—'} | {handoff} | {tried} | "
                     f"{'✓' if s.success else '✗'} |")
        prev = s.policy
    for name, path in r.artifacts.items():
        lines.append(f"\n- {name}: `{path}`")
    return "\n".join(lines) + "\n"
