"""Benchmark "understanding": does each check tell nominal observations from the perturbation it
should detect? AUROC per (check, perturbation) pair on observations recorded in real LIBERO sessions.

``roboharness bench understanding [--quick]`` writes bench-results/understanding.json.

One libero_goal scene; nominal episodes use LIBERO's initial states 0…n−1; each perturbed condition
uses the same initial states with the perturbation at ``SEVERITY``. Reference data (what a policy
"knows") come from *other* initial states (n…n+m−1), nominal: the visual-context bank and the
state-compatibility region. Scores are oriented so that a higher value means "looks perturbed":

| check | signal (higher = perturbed) | perturbations |
| --- | --- | --- |
| input quality | 1 − quality score | sensor_noise, lighting |
| visual context | 1 − mean top-5 cosine to the nominal bank | camera, background |
| pose uncertainty | max object position std over a 10-reading window | sensor_noise (pose noise) |
| state compatibility | support distance to nominal start states | robot_init |
| semantic context | 1 − best card similarity | out-of-competence instructions vs LIBERO instructions and their paraphrases |

The scene-description check against ground truth on ``roboharness_lh`` needs that suite; it is
reported as not run while the suite is missing.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from core.bench import BenchReport

SEVERITY = 0.5
TASK = ("libero_goal", "put_the_bowl_on_the_plate")
OUT_OF_COMPETENCE = (
    "fold the towel in half", "pour the water into the glass", "wipe the table with the sponge",
    "hang the mug on the rack", "plug the cable into the socket", "screw the lid onto the jar",
    "cut the bread into slices", "sweep the crumbs off the table", "water the plant", "tie the shoelaces",
)


def auroc(nominal: list[float], perturbed: list[float]) -> float:
    """P(score of a perturbed sample > score of a nominal one), ties counted half (Mann–Whitney)."""
    a, b = np.asarray(nominal, float), np.asarray(perturbed, float)
    greater = (b[:, None] > a[None, :]).sum() + 0.5 * (b[:, None] == a[None, :]).sum()
    return float(greater / (len(a) * len(b)))


def _episode(session: Any, perturbation: Any, init: int) -> tuple[Any, list[Any]]:
    session.set_perturbation(perturbation)
    session.reset(seed=init, init_state=init)
    obs = session.observe(("agentview",))
    window = [session.observe().perception for _ in range(10)]
    return obs, window


def _sim_rows(quick: bool) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    from memory_store.bridge import AnchorWindow, BridgeConfig, build_distribution
    from memory_store.encoders import SceneCNNEncoder
    from sim.session import create_session
    from sim.suites import get_task
    from sim.types import Perturbation
    from tools.understanding import pose as ps
    from tools.understanding import quality as qa

    n, m = (8, 8) if quick else (20, 15)
    enc = SceneCNNEncoder()
    session = create_session(get_task(*TASK), seed=0, init_state=0)
    t0 = time.perf_counter()
    try:
        bank_imgs, bank_states = [], []
        for init in range(n, n + m):
            obs, _ = _episode(session, None, init)
            bank_imgs.append(obs.images["agentview"])
            bank_states.append(obs.robot_state)
        bank = enc.encode(bank_imgs)
        anchors = [AnchorWindow(f"start{i}", f"start{i}", s[None], 0) for i, s in enumerate(bank_states)]
        region = build_distribution(anchors, BridgeConfig(l=0, estimator="knn"))
        signals: dict[str, dict[str, list[float]]] = {}
        for cond in ("nominal", "sensor_noise", "lighting", "camera", "background", "robot_init"):
            pert = None if cond == "nominal" else Perturbation(cond, SEVERITY)
            sig: dict[str, list[float]] = {"quality": [], "visual": [], "pose": [], "state": []}
            for init in range(n):
                obs, window = _episode(session, pert, init)
                img = obs.images["agentview"]
                sig["quality"].append(1.0 - qa.assess(img)[2])
                q = enc.encode([img])[0]
                sig["visual"].append(1.0 - float(np.sort(bank @ q)[-5:].mean()))
                sig["pose"].append(max(s.position_std for s in ps.pose_statistics(window).values()))
                sig["state"].append(float(region.support_distance(obs.robot_state)[0]))
            signals[cond] = sig
    finally:
        session.set_perturbation(None)
        session.close()
    pairs = [("input_quality", "quality", "sensor_noise"), ("input_quality", "quality", "lighting"),
             ("visual_context", "visual", "camera"), ("visual_context", "visual", "background"),
             ("pose_uncertainty", "pose", "sensor_noise"), ("state_compatibility", "state", "robot_init")]
    rows = []
    for check, key, cond in pairs:
        nom, per = signals["nominal"][key], signals[cond][key]
        rows.append({"check": check, "perturbation": f"{cond}@{SEVERITY}", "n_nominal": len(nom),
                     "n_perturbed": len(per), "auroc": auroc(nom, per),
                     "nominal_mean": float(np.mean(nom)), "perturbed_mean": float(np.mean(per))})
    return rows, {"sim_seconds": time.perf_counter() - t0, "episodes_per_condition": n, "reference_episodes": m}


def _semantic_rows() -> list[dict[str, Any]]:
    from memory_store.encoders import shared_text_encoder
    from policies.cards import CardRepository
    from sim.paraphrase import paraphrase
    from sim.suites import list_tasks
    from tools.understanding.context import card_texts, similarity_by_policy

    enc = shared_text_encoder()
    refs = {}
    for card in CardRepository().all():
        texts = card_texts(card)
        refs[card.name] = (enc.encode(texts), texts)
    originals = [t.instruction for t in list_tasks("libero_goal")]
    paraphrased = [paraphrase(s, 1.0, i) for i, s in enumerate(originals)]

    def signal(text: str) -> float:
        return 1.0 - max(s.similarity for s in similarity_by_policy(enc.encode([text]), refs, top_k=2))

    nom = [signal(t) for t in originals]
    par = [signal(t) for t in paraphrased]
    ooc = [signal(t) for t in OUT_OF_COMPETENCE]
    return [
        {"check": "semantic_context", "perturbation": "out_of_competence vs original", "n_nominal": len(nom),
         "n_perturbed": len(ooc), "auroc": auroc(nom, ooc), "nominal_mean": float(np.mean(nom)),
         "perturbed_mean": float(np.mean(ooc))},
        {"check": "semantic_context", "perturbation": "out_of_competence vs paraphrased", "n_nominal": len(par),
         "n_perturbed": len(ooc), "auroc": auroc(par, ooc), "nominal_mean": float(np.mean(par)),
         "perturbed_mean": float(np.mean(ooc))},
    ]


def run(quick: bool = False) -> BenchReport:
    rows, meta = _sim_rows(quick)
    rows += _semantic_rows()
    below = [f"{r['check']} vs {r['perturbation']}: {r['auroc']:.3f}" for r in rows if r["auroc"] < 0.9]
    notes = [f"Scene {TASK[0]}/{TASK[1]}, severity {SEVERITY}; nominal = LIBERO init states 0..n-1, "
             "reference (bank / region) = other nominal init states.",
             "Scene-description accuracy on roboharness_lh referring expressions: NOT run (suite not available "
             "to this benchmark yet).",
             ("pairs below the 0.9 AUROC target: " + "; ".join(below)) if below else "every pair reached AUROC >= 0.9"]
    figures = {f"auroc.{r['check']}.{r['perturbation']}": r["auroc"] for r in rows} | meta
    return BenchReport("understanding", figures, rows=rows, notes=notes)
