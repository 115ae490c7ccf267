"""The bridge's anchors from the real memory store: N_t = Retrieve_{M_{k+1}}(g_{t+1}, o_t), then
each anchor's linked neighbours ±l from its trajectory (``MemoryStore.get_node(id, window=l)``).

Only the next policy's bank is searched (``policy=``), successful trajectories by default (the
in-distribution region of a policy is where it *worked*), and bridge trajectories are kept out of
the anchors so a bridge never bridges to another bridge's states.

**Open-hand fallback.** When every retrieved anchor node has the hand shut, the observation
matched the next policy's *carrying* phase (lh09: TAMP's terminal scene looked most like
bc_pickplace moving the ramekin; 3 of its first 9 seeds). A bridge cannot put the object in the hand
(``bridge.targets``, ``hand_closed``): the open-hand states of such windows are the ones before
the grasp, which score behind the anchors (f < 0), or after the release, with the next policy's task
already done in another scene; on lh09 no target was admissible. The search is then widened
(``fallback_factor`` × K_vis nodes by the same ranking) and the best-ranked anchors whose own hand
is open are taken: the nearest phase of the next policy a bridge can actually reach. A retrieval
with any open-hand anchor is returned unchanged.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from bridge.targets import AnchorWindow, hand_closed
from core.errors import NoAdmissibleTarget, UnknownPolicy


def anchors_from_store(store: Any, policy: str, instruction: str, image: NDArray[np.uint8] | None = None, *,
                       k_text: int = 64, k_vis: int = 8, l: int = 6,  # noqa: E741 -- the paper's name
                       success_only: bool = True, include_bridges: bool = False,
                       fallback_factor: int = 8) -> list[AnchorWindow]:
    """Retrieve anchors from ``policy``'s memory bank and expand each along its trajectory
    (with the open-hand fallback of the module docstring)."""
    known = list(store.policies())
    if policy not in known:
        raise UnknownPolicy(policy, known, field="policy",
                            hint="the policy has no trajectories in memory; record rollouts of it first")
    nodes = store.retrieve(instruction, image, k_text=k_text, k_vis=k_vis, policy=policy,
                           success_only=success_only)
    out = _windows(store, nodes, l, include_bridges)
    if out and fallback_factor > 1 and all(hand_closed(a.states[a.anchor_index])[0] for a in out):
        wider = store.retrieve(instruction, image, k_text=k_text, k_vis=k_vis * fallback_factor, policy=policy,
                               success_only=success_only)
        reachable = [a for a in _windows(store, wider, l, include_bridges)
                     if not hand_closed(a.states[a.anchor_index])[0]]
        out = reachable[:k_vis] or out  # none open even then: the bridge reports hand_closed
    if not out:
        what = "successful " if success_only else ""
        raise NoAdmissibleTarget(
            f"the memory bank of policy {policy!r} has no {what}nodes retrievable for {instruction!r}; "
            "record successful rollouts of that policy on this subtask first",
            details={"stage": "anchors", "policy": policy})
    return out


def _windows(store: Any, nodes: Any, l: int, include_bridges: bool) -> list[AnchorWindow]:  # noqa: E741
    """Each retrieved node expanded ±l along its trajectory; bridge trajectories left out unless asked."""
    out: list[AnchorWindow] = []
    bridge_cache: dict[int, bool] = {}
    for n in nodes:
        if not include_bridges:
            if n.trajectory_id not in bridge_cache:
                bridge_cache[n.trajectory_id] = bool(store.get_trajectory(n.trajectory_id)[0].is_bridge)
            if bridge_cache[n.trajectory_id]:
                continue
        window = store.get_node(n.node_id, window=l)
        ids = [x.id for x in window.neighbours]
        states = np.stack([np.asarray(x.robot_state, dtype=float) for x in window.neighbours])
        sim = n.visual_score if n.visual_score is not None else n.text_score
        out.append(AnchorWindow(str(n.node_id), str(n.trajectory_id), states, ids.index(n.node_id),
                                similarity=float(sim), policy=n.policy))
    return out
