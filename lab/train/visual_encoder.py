"""`roboharness train visual_encoder`: train the default visual encoder on LIBERO frames, fixed seed.

Frames are rendered from real LIBERO scenes (MuJoCo, agentview camera) while the arm moves under
smoothed random actions, under nominal conditions and under varied ones (scaled scene lighting,
a jittered camera). The objective is scene classification with a cosine head plus photometric
augmentation, so that frames of one scene embed close together whatever the lighting and frames of
different scenes far apart, and an auxiliary regression of the arm's end-effector position and
gripper opening from the embedding, so that within one scene the embedding still tells the stages
of a motion apart — what the visual stage of retrieval (nodes of one instruction) needs. A held-out split (its own
initial states and conditions) gives the accuracy written into the weight file's metadata.
"""

from __future__ import annotations

import hashlib
import json
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from core.paths import VISUAL_ENCODER_WEIGHTS, data_home
from memory_store.visual_cnn import build_network, preprocess
from sim.libero_setup import ensure_libero

WEIGHTS_PATH = VISUAL_ENCODER_WEIGHTS

# (suite, task index, scene label): one task per distinct LIBERO scene.
FULL_SCENES: tuple[tuple[str, int, str], ...] = (
    ("libero_goal", 0, "libero_goal_scene"),
    ("libero_spatial", 0, "libero_spatial_scene"),
    ("libero_object", 0, "libero_object_scene"),
    ("libero_10", 0, "LIVING_ROOM_SCENE2"),
    ("libero_10", 2, "KITCHEN_SCENE3"),
    ("libero_10", 5, "STUDY_SCENE1"),
)
TINY_SCENES = FULL_SCENES[:2]


@dataclass(frozen=True)
class RenderPlan:
    segments: int  # initial states per scene
    steps: int  # frames per segment
    epochs: int


def _render_scene(suite: str, index: int, plan: RenderPlan,
                  rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Frames (N, 128, 128, 3) uint8, their segment ids, and the arm state (N, 5): eef xyz, fingers."""

    ensure_libero()
    import os

    from libero.libero import benchmark, get_libero_path
    from libero.libero.envs import OffScreenRenderEnv

    task_suite = benchmark.get_benchmark_dict()[suite]()
    task = task_suite.get_task(index)
    bddl = os.path.join(get_libero_path("bddl_files"), task.problem_folder, task.bddl_file)
    init_states = task_suite.get_task_init_states(index)
    env = OffScreenRenderEnv(bddl_file_name=bddl, camera_heights=128, camera_widths=128,
                             camera_names=["agentview"])
    frames: list[np.ndarray] = []
    segment_ids: list[int] = []
    arm: list[np.ndarray] = []
    try:
        model = env.sim.model
        light0 = model.light_diffuse.copy()
        cam0 = model.cam_pos.copy()
        for seg in range(plan.segments):
            env.reset()
            env.set_init_state(init_states[seg % len(init_states)])
            varied = seg % 2 == 1  # alternate nominal and varied conditions
            model.light_diffuse[:] = light0 * (rng.uniform(0.35, 1.6) if varied else 1.0)
            model.cam_pos[:] = cam0 + (rng.normal(0.0, 0.02, cam0.shape) if varied else 0.0)
            action = np.zeros(7)
            for _ in range(plan.steps):
                action = 0.8 * action + 0.2 * rng.uniform(-1, 1, 7)
                obs, _, _, _ = env.step(action)
                frames.append(np.asarray(obs["agentview_image"], dtype=np.uint8).copy())
                segment_ids.append(seg)
                arm.append(np.concatenate([obs["robot0_eef_pos"], obs["robot0_gripper_qpos"]]))
        model.light_diffuse[:] = light0
        model.cam_pos[:] = cam0
    finally:
        env.close()
    return np.stack(frames), np.asarray(segment_ids), np.stack(arm).astype(np.float32)


def _frames(scenes: tuple[tuple[str, int, str], ...], plan: RenderPlan, rng: np.random.Generator, seed: int,
            t0: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Rendered frames, cached under $ROBOHARNESS_HOME/cache keyed by what determines them (rendering
    is most of the cost on a CPU: about 80 ms per frame plus 3-18 s per scene)."""

    key = hashlib.sha256(repr((scenes, plan.segments, plan.steps, seed, "v1")).encode()).hexdigest()[:16]
    cache = data_home() / "cache" / f"visual_frames_{key}.npz"
    if cache.exists():
        with np.load(cache, allow_pickle=False) as d:
            print(f"using cached frames {cache}", flush=True)
            return d["images"], d["labels"], d["segments"], d["arm"]
    xs, ys, segs, arms = [], [], [], []
    for label, (suite, index, _name) in enumerate(scenes):
        frames, seg, arm = _render_scene(suite, index, plan, rng)
        xs.append(frames)
        arms.append(arm)
        ys.append(np.full(len(frames), label))
        segs.append(seg)
        print(f"rendered {len(frames)} frames of {suite}[{index}] ({time.time() - t0:.0f} s)", flush=True)
    out = np.concatenate(xs), np.concatenate(ys), np.concatenate(segs), np.concatenate(arms)
    cache.parent.mkdir(parents=True, exist_ok=True)
    tmp = cache.with_name(cache.name + ".tmp.npz")
    np.savez(tmp, images=out[0], labels=out[1], segments=out[2], arm=out[3])
    tmp.replace(cache)
    return out


def _augment(x: Any, gen: Any) -> Any:
    """Photometric and small geometric jitter; a vertical flip so either image convention embeds alike."""
    import torch

    n = x.shape[0]
    scale = torch.empty(n, 1, 1, 1).uniform_(0.6, 1.4, generator=gen)
    shift = torch.empty(n, 1, 1, 1).uniform_(-0.25, 0.25, generator=gen)
    x = (x + 1.0) * scale - 1.0 + shift
    x = x + 0.05 * torch.randn(x.shape, generator=gen)
    flip = torch.rand(n, generator=gen) < 0.5
    x[flip] = x[flip].flip(-2)
    dx, dy = (int(v) for v in torch.randint(-4, 5, (2,), generator=gen))
    x = torch.roll(x, shifts=(dy, dx), dims=(-2, -1))
    return x.clamp(-1.5, 1.5)


def train(tiny: bool = False, seed: int = 0, out: str | None = None) -> int:
    """Render frames, train, write the weights (state dict + metadata). Returns 0 on success."""
    import torch


    t0 = time.time()
    torch.manual_seed(seed)
    rng = np.random.default_rng(seed)
    scenes = TINY_SCENES if tiny else FULL_SCENES
    plan = RenderPlan(segments=2, steps=6, epochs=2) if tiny else RenderPlan(segments=4, steps=40, epochs=15)
    images, label_arr, seg_ids, arm_all = _frames(scenes, plan, rng, seed, t0)
    labels = torch.from_numpy(label_arr).long()
    arm_std = (arm_all - arm_all.mean(0)) / (arm_all.std(0) + 1e-6)
    targets = torch.from_numpy(arm_std.astype(np.float32))
    # Hold out the last segment of each scene (a varied-condition one): unseen states and lighting.
    held = seg_ids == plan.segments - 1
    x_all = preprocess(images)
    x_tr, y_tr, a_tr = x_all[~held], labels[~held], targets[~held]
    x_va, y_va = x_all[held], labels[held]

    net = build_network(n_classes=len(scenes))
    regress = torch.nn.Linear(net.project.out_features, targets.shape[1])  # training-only head
    opt = torch.optim.AdamW([*net.parameters(), *regress.parameters()], lr=3e-3, weight_decay=1e-4)
    gen = torch.Generator().manual_seed(seed)
    batch = 64
    for epoch in range(plan.epochs):
        net.train()
        order = torch.randperm(len(x_tr), generator=gen)
        total = 0.0
        for i in range(0, len(order), batch):
            idx = order[i:i + batch]
            z = net.embed(_augment(x_tr[idx].clone(), gen))
            loss = torch.nn.functional.cross_entropy(net.classify(z), y_tr[idx]) + \
                torch.nn.functional.mse_loss(regress(z), a_tr[idx])
            opt.zero_grad()
            loss.backward()
            opt.step()
            total += float(loss.detach()) * len(idx)
        print(f"epoch {epoch + 1}/{plan.epochs} loss {total / len(x_tr):.3f} ({time.time() - t0:.0f} s)", flush=True)
    net.eval()
    with torch.no_grad():
        val_acc = float((net(x_va).argmax(1) == y_va).float().mean()) if len(x_va) else float("nan")
        z = net.embed(x_va)
        sims = (z @ z.t()).numpy()
        z_tr = net.embed(x_tr).numpy()
    same = (y_va[:, None] == y_va[None, :]).numpy()
    np.fill_diagonal(same, False)
    off = ~same
    np.fill_diagonal(off, False)
    # Within a scene: does the visually nearest training frame show the arm where it is? Compare the
    # end-effector distance of the nearest neighbour with that of a random frame of the same scene.
    eef_va, eef_tr = arm_all[held][:, :3], arm_all[~held][:, :3]
    y_tr_np, y_va_np, z_va = y_tr.numpy(), y_va.numpy(), z.numpy()
    nn_err, rand_err = [], []
    for i in range(len(z_va)):
        pool = np.nonzero(y_tr_np == y_va_np[i])[0]
        j = pool[int(np.argmax(z_tr[pool] @ z_va[i]))]
        nn_err.append(float(np.linalg.norm(eef_tr[j] - eef_va[i])))
        rand_err.append(float(np.linalg.norm(eef_tr[pool] - eef_va[i], axis=1).mean()))
    meta = {
        "name": "roboharness-scene-cnn",
        "seed": seed,
        "tiny": tiny,
        "scenes": [s[2] for s in scenes],
        "frames": int(len(images)),
        "held_out_frames": int(held.sum()),
        "held_out_accuracy": val_acc,
        "held_out_mean_cos_same_scene": float(sims[same].mean()) if same.any() else None,
        "held_out_mean_cos_other_scene": float(sims[off].mean()) if off.any() else None,
        "held_out_nn_eef_error_m": float(np.mean(nn_err)) if nn_err else None,
        "held_out_random_same_scene_eef_error_m": float(np.mean(rand_err)) if rand_err else None,
        "seconds": round(time.time() - t0, 1),
    }
    state = {k: v for k, v in net.state_dict().items() if not k.startswith("head.")}
    path = Path(out) if out else WEIGHTS_PATH
    path.parent.mkdir(parents=True, exist_ok=True)
    torch.save({"state_dict": state, "meta": json.dumps(meta)}, path)
    digest = hashlib.sha256(path.read_bytes()).hexdigest()[:12]
    print(json.dumps({**meta, "path": str(path), "bytes": path.stat().st_size, "sha256_12": digest}, indent=1))
    return 0
