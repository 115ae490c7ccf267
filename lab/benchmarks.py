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


def load_benchmark(name: str) -> Callable[..., BenchReport]:
    if name not in BENCHMARKS:
        raise NotFound(name, BENCHMARKS)
    return BENCHMARKS[name]
