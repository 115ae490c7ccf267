"""Every benchmark behind `roboharness bench NAME`: name -> a function of ``quick`` returning a BenchReport."""

from __future__ import annotations

from collections.abc import Callable

from core.errors import NotFound
from lab.bench import (
    bridge,
    episode,
    evolution,
    expert,
    fuzz,
    grounding,
    language,
    memory,
    policies,
    scale,
    server,
    sim,
    tamp,
    understanding,
)
from lab.capability import matrix
from lab.report import BenchReport

BENCHMARKS: dict[str, Callable[..., BenchReport]] = {
    "sim": sim.run,
    "server": server.run,
    "memory": memory.run,
    "policies": policies.run,
    "understanding": understanding.run,
    "bridge": bridge.run,
    "handoff": bridge.run_handoff,
    "evolution": evolution.run,
    "grounding": grounding.run,
    "language": language.run,
    "tamp": tamp.run,
    "capability": matrix.run,
    "expert": expert.run,
    "episode": episode.run,
    "scale": scale.run,
    "fuzz": fuzz.run,
}

# What each measures, for `roboharness bench --list`.
DESCRIPTIONS: dict[str, str] = {
    "sim": "env creation, physics steps/s with cameras off, on-demand frames/s",
    "server": "what the tool server adds to an MCP round trip (in-process, stdio, HTTP)",
    "memory": "retrieval latency and recall, insert throughput, footprint, at 10^4-10^6 nodes",
    "policies": "the privileged expert per skill; TAMP on the roboharness_lh stages and its refusals",
    "understanding": "AUROC of each understanding check against the perturbation it should detect",
    "bridge": "Memory Bridge construction time and what its ranking model adds (synthetic banks)",
    "handoff": "policy B's success after policy A, with and without the bridge (real LIBERO sessions)",
    "evolution": "the learning curve of evolution over a stream of roboharness_lh episodes",
    "grounding": "does the agent's plan name the right objects on roboharness_lh",
    "language": "does the agent's plan of every LIBERO and roboharness_lh instruction reach its goal",
    "tamp": "TAMP inside its competence (libero_goal scene, perturbed too) and its refusals outside it",
    "capability": "every policy x skill type x start condition x perturbation (resumable)",
    "expert": "the privileged expert on every LIBERO task, per skill, on dev states (resumable)",
    "episode": "where a scripted agent's episode spends its time, against its physics",
    "scale": "process pool and Ray against one process; a shared memory bank's latency and writers",
    "fuzz": "schemathesis against the running HTTP app, every response counted",
}


def load_benchmark(name: str) -> Callable[..., BenchReport]:
    if name not in BENCHMARKS:
        raise NotFound(name, BENCHMARKS)
    return BENCHMARKS[name]
