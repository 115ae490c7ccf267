"""Benchmark "understanding": does each check tell nominal observations from the perturbation it
should detect? AUROC per (check, perturbation) pair on observations recorded in real LIBERO sessions.

``roboharness bench understanding [--quick]`` writes bench-results/understanding.json.

One libero_goal scene; nominal episodes use LIBERO's initial states 0…n−1; each perturbed condition
uses the same initial states with the perturbation at ``SEVERITY``. Reference data (what a policy
"knows") come from *other* initial states (n…n+m−1), nominal: the visual-context bank and the
state-compatibility region. Scores are oriented so that a higher value means "looks perturbed":

| check | signal (higher = perturbed) | perturbations |
| --- | --- | --- |
| input quality | 1 − quality score, against the bank's photometric reference | sensor_noise, lighting |
| visual context | 1 − mean top-5 similarity (CNN + layout) to the nominal bank | camera, background |
| pose uncertainty | max object position std over a 10-reading window | sensor_noise (pose noise) |
| state compatibility | support distance to nominal start states | robot_init |
| semantic context | 1 − best card similarity | out-of-competence instructions vs LIBERO instructions and paraphrases |

Frames are rendered at 128 px (the tools' default, for the absolute quality metrics) and at memory's
frame size (``policies.recording.IMAGE_SIZE``, for whatever is compared with memory), as the tools do.
The input-quality and visual-context scores are computed by the same functions the tools call
(``quality.assess`` with a ``PhotometricReference`` built from the bank; ``context.visual_vectors`` with
the configured layout weight; the banks are smaller than the tool's
``layout_candidates`` shortlist, so every bank frame is compared on layout); their parameters are
ParamStore defaults. Absolute-only quality (no reference) and CNN-only visual context are reported alongside
as ablation rows, so the effect of each part is visible.

The scene-description check against ground truth on ``roboharness_lh`` needs that suite; it is
reported as not run while the suite is missing.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from bridge.targets import AnchorWindow, BridgeConfig, build_distribution
from core.params import DEFAULT_SPECS
from lab.report import BenchReport
from memory_store.encoders import SceneCNNEncoder, shared_text_encoder
from policies.cards import CardRepository
from policies.recording import IMAGE_SIZE
from sim.paraphrase import paraphrase
from sim.session import create_session
from sim.suites import get_task, list_tasks
from sim.types import Perturbation
from tools.understanding import context as cx
from tools.understanding import pose as ps
from tools.understanding import quality as qa
from tools.understanding.context import card_texts, similarity_by_policy
from tools.understanding.references import LAYOUT
from tools.understanding.tools import quality_config

SEVERITY = 0.5
# Full mode only: the two pairs this benchmark once missed, at milder severities, to show where
# detection fades (reported, not part of the 0.9 target, which is set at SEVERITY).
SWEEP = {"lighting": (0.1, 0.25), "camera": (0.1, 0.25)}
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


MOTION_STEPS = 12  # smoothed random arm actions before the "arm moving" frame


def _episode(session: Any, perturbation: Any, init: int, size: int) -> tuple[Any, list[Any], Any]:
    """The first observation, a 10-reading perception window, and the observation after the arm has
    moved for MOTION_STEPS smoothed random actions (seeded by the initial state, so a perturbed
    episode repeats the nominal one's motion). Each observation carries the agentview frame at full
    resolution and, as ``images["small"]``, at memory's frame size."""
    session.set_perturbation(perturbation)
    session.reset(seed=init, init_state=init)
    obs = session.observe(("agentview",))  # full resolution (128): the absolute quality metrics
    obs.images["small"] = session.observe(("agentview",), size=size).images["agentview"]
    window = [session.observe().perception for _ in range(10)]
    rng = np.random.default_rng([init, 7])
    action = np.zeros(7)
    for _ in range(MOTION_STEPS):
        action = 0.8 * action + 0.2 * rng.uniform(-1.0, 1.0, 7)
        action[6] = -1.0  # gripper open: the arm moves, nothing is grasped
        session.step(action)
    moving = session.observe(("agentview",))
    moving.images["small"] = session.observe(("agentview",), size=size).images["agentview"]
    return obs, window, moving


class _Defaults:
    """The parameter grid's default values, read like a ParamStore (no file)."""

    def __init__(self) -> None:

        self._values = {s.name: s.default for s in DEFAULT_SPECS}

    def get(self, name: str) -> Any:
        return self._values[name]


def _defaults() -> tuple[Any, float, dict[str, float]]:
    """(quality config, layout weight, verdict thresholds on the 1 − score signal) from the defaults."""

    d = _Defaults()
    flags = {"quality": 1.0 - float(d.get("understanding.quality_threshold")),
             "visual": 1.0 - float(d.get("understanding.visual_threshold"))}
    return quality_config(d), float(d.get("understanding.visual.w_layout")), flags


def _sim_rows(quick: bool) -> tuple[list[dict[str, Any]], dict[str, Any]]:

    n, m = (4, 4) if quick else (20, 15)  # quick: a smoke run (lab/bench/quick.py), AUROCs of 4 against 4
    cfg, w_layout, flags = _defaults()
    enc = SceneCNNEncoder()
    session = create_session(get_task(*TASK), seed=0, init_state=0)
    t0 = time.perf_counter()
    try:
        bank_imgs, bank_states, bank_moving = [], [], []
        for init in range(n, n + m):
            obs, _, moving = _episode(session, None, init, IMAGE_SIZE)
            bank_imgs.append(obs.images["small"])  # what memory stores
            bank_states.append(obs.robot_state)
            bank_moving.append(moving.images["small"])
        bank_cnn = enc.encode(bank_imgs)
        bank = cx.visual_vectors(bank_cnn, LAYOUT.encode(bank_imgs), w_layout)
        reference = qa.PhotometricReference.from_images(bank_imgs)
        # The "arm moving" protocol: memory holds frames of motion too (as rollouts do), and the
        # queries are frames mid-motion: does the arm's own motion raise false alarms?
        both = bank_imgs + bank_moving
        bank_both = cx.visual_vectors(enc.encode(both), LAYOUT.encode(both), w_layout)
        reference_both = qa.PhotometricReference.from_images(both)
        anchors = [AnchorWindow(f"start{i}", f"start{i}", s[None], 0) for i, s in enumerate(bank_states)]
        region = build_distribution(anchors, BridgeConfig(l=0, estimator="knn"))
        signals: dict[str, dict[str, list[float]]] = {}
        conditions = [(c, c, SEVERITY) for c in ("nominal", "sensor_noise", "lighting", "camera", "background",
                                                  "robot_init")]
        if not quick:
            conditions += [(f"{c}@{sev}", c, sev) for c, sevs in SWEEP.items() for sev in sevs]
        for cond, category, severity in conditions:
            pert = None if cond == "nominal" else Perturbation(category, severity)
            sig: dict[str, list[float]] = {k: [] for k in ("quality", "quality_abs", "visual", "visual_cnn",
                                                           "pose", "state", "quality_moving", "visual_moving")}
            for init in range(n):
                obs, window, moving = _episode(session, pert, init, IMAGE_SIZE)
                img, small = obs.images["agentview"], obs.images["small"]
                sig["quality"].append(1.0 - qa.assess(img, cfg, reference, small)[2])
                sig["quality_abs"].append(1.0 - qa.assess(img, cfg)[2])
                q_cnn = enc.encode([small])
                q = cx.visual_vectors(q_cnn, LAYOUT.encode([small]), w_layout)[0]
                sig["visual"].append(1.0 - float(np.sort(bank @ q)[-5:].mean()))
                sig["visual_cnn"].append(1.0 - float(np.sort(bank_cnn @ q_cnn[0])[-5:].mean()))
                sig["pose"].append(max(s.position_std for s in ps.pose_statistics(window).values()))
                sig["state"].append(float(region.support_distance(obs.robot_state)[0]))
                m_img, m_small = moving.images["agentview"], moving.images["small"]
                sig["quality_moving"].append(1.0 - qa.assess(m_img, cfg, reference_both, m_small)[2])
                q_m = cx.visual_vectors(enc.encode([m_small]), LAYOUT.encode([m_small]), w_layout)[0]
                sig["visual_moving"].append(1.0 - float(np.sort(bank_both @ q_m)[-5:].mean()))
            signals[cond] = sig
    finally:
        session.set_perturbation(None)
        session.close()
    pairs = [("input_quality", "quality", "sensor_noise"), ("input_quality", "quality", "lighting"),
             ("visual_context", "visual", "camera"), ("visual_context", "visual", "background"),
             ("pose_uncertainty", "pose", "sensor_noise"), ("state_compatibility", "state", "robot_init"),
             ("input_quality[arm moving]", "quality_moving", "sensor_noise"),
             ("input_quality[arm moving]", "quality_moving", "lighting"),
             ("visual_context[arm moving]", "visual_moving", "camera"),
             ("visual_context[arm moving]", "visual_moving", "background"),
             ("input_quality[absolute only, ablation]", "quality_abs", "sensor_noise"),
             ("input_quality[absolute only, ablation]", "quality_abs", "lighting"),
             ("visual_context[CNN only, ablation]", "visual_cnn", "camera"),
             ("visual_context[CNN only, ablation]", "visual_cnn", "background")]
    if not quick:
        pairs += [(f"{check}[severity sweep]", key, f"{c}@{sev}") for c, sevs in SWEEP.items() for sev in sevs
                  for check, key in (("input_quality", "quality"), ("visual_context", "visual"),
                                     ("input_quality[absolute only, ablation]", "quality_abs"),
                                     ("visual_context[CNN only, ablation]", "visual_cnn"))
                  if (c == "lighting") == key.startswith("quality")]
    rows = []
    for check, key, cond in pairs:
        nom, per = signals["nominal"][key], signals[cond][key]
        rows.append({"check": check, "perturbation": cond if "@" in cond else f"{cond}@{SEVERITY}",
                     "n_nominal": len(nom), "n_perturbed": len(per), "auroc": auroc(nom, per),
                     "nominal_mean": float(np.mean(nom)), "perturbed_mean": float(np.mean(per)),
                     "nominal_max": float(np.max(nom)), "perturbed_min": float(np.min(per))})
        # The tool's verdict at the default threshold (flagged = 'poor' / 'unfamiliar'); not for ablations.
        if key.split("_")[0] in flags and key.split("_")[-1] not in ("abs", "cnn"):
            flag = flags[key.split("_")[0]]
            rows[-1] |= {"verdict_threshold": 1.0 - flag,
                         "nominal_flagged": float(np.mean(np.asarray(nom) > flag)),
                         "perturbed_flagged": float(np.mean(np.asarray(per) > flag))}
    return rows, {"sim_seconds": time.perf_counter() - t0, "episodes_per_condition": n, "reference_episodes": m,
                  "image_size": IMAGE_SIZE, "w_layout": w_layout}


def _semantic_rows() -> list[dict[str, Any]]:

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
    below = [f"{r['check']} vs {r['perturbation']}: {r['auroc']:.3f}" for r in rows
             if r["auroc"] < 0.9 and "[" not in r["check"]]
    notes = [f"Scene {TASK[0]}/{TASK[1]}, severity {SEVERITY}; nominal = LIBERO init states 0..n-1, "
             "reference (bank / region) = other nominal init states.",
             f"[arm moving] rows: frames after {MOTION_STEPS} smoothed random arm actions (same actions per "
             "init state in every condition); reference = the bank's first and moving frames.",
             "[ablation] rows: the checks as they were before the reference / layout parts "
             "(absolute metrics only; scene-CNN cosine only).",
             f"[severity sweep] rows (full mode): {SWEEP} — milder perturbations, outside the target.",
             "verdict_threshold / *_flagged: the tool's verdict at the ParamStore default threshold "
             "(flagged = 'poor' or 'unfamiliar').",
             "Scene-description accuracy on roboharness_lh referring expressions: NOT run (suite not available "
             "to this benchmark yet).",
             ("pairs below the 0.9 AUROC target: " + "; ".join(below)) if below else "every pair reached AUROC >= 0.9"]
    figures = {f"auroc.{r['check']}.{r['perturbation']}": r["auroc"] for r in rows} | meta
    return BenchReport("understanding", figures, rows=rows, notes=notes)
