"""bc_libero's training set and training loop on recorded-episode files (no simulator needed here).

The episodes are written in the generator's own file format (lab/train/libero_demos.save_episode)
with seeded random contents; what is checked is how they become samples and how training resumes.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from lab.train import libero_data
from lab.train.libero_demos import save_episode
from lab.train.libero_train import LiberoTrainConfig, train

BODIES = ["akita_black_bowl_1", "akita_black_bowl_2", "plate_1", "wooden_cabinet_1"]
JOINTS = ["wooden_cabinet_1_top_level", "wooden_cabinet_1_bottom_level"]
PLAN = [{"skill": "open", "obj": "wooden_cabinet_1_top_region", "target": None, "success": True, "steps": 20},
        {"skill": "pick_place_in", "obj": "akita_black_bowl_1", "target": "wooden_cabinet_1_top_region",
         "success": False, "steps": 20}]


def _episode(rng: np.random.Generator, i: int, success: bool) -> dict:
    T, B, J = 40, len(BODIES), len(JOINTS)
    f32 = np.float32
    return {
        "robot": rng.normal(size=(T, 16)).astype(f32),
        "pos": rng.normal(size=(T, B, 3)).astype(f32),
        "quat": np.tile([0, 0, 0, 1.0], (T, B, 1)).astype(f32),
        "box": rng.normal(size=(T, B, 6)).astype(f32),
        "joints": rng.normal(size=(T, J)).astype(f32),
        "action": np.clip(rng.normal(size=(T, 7)), -1, 1).astype(f32),
        "stage": np.repeat([0, 1], T // 2).astype(np.int16),
        "bodies": np.array(BODIES),
        "joint_names": np.array(JOINTS),
        "meta": np.array(
            json.dumps(
                {
                    "suite": "libero_goal",
                    "task_index": i,
                    "instruction": f"task {i}",
                    "init_state": 0,
                    "variant": "clean",
                    "success": success,
                    "steps": T,
                    "plan": PLAN,
                    "wall_s": 1.0,
                }
            )
        ),
    }


@pytest.fixture(scope="module")
def data(tmp_path_factory) -> libero_data.LiberoData:
    root = tmp_path_factory.mktemp("episodes")
    rng = np.random.default_rng(0)
    files = []
    for i, ok in enumerate((True, False)):
        p = root / "libero_goal" / f"{i:03d}" / "s00-clean.npz"
        save_episode(p, _episode(rng, i, ok))
        files.append(p)
    return libero_data.build(files, chunk=4, lead=2)


def test_a_failed_task_gives_only_its_successful_subtasks_and_only_successful_tasks_the_task_view(data):
    assert data.n == 80
    assert data.task_ok.tolist() == [True] * 40 + [False] * 40
    assert data.sub_ok.tolist() == ([True] * 20 + [False] * 20) * 2
    assert len(data.samples()) == 40 + 40


def test_the_two_views_differ_in_words_roles_skill_and_label_segments(data):
    b = libero_data.batch(data, np.array([19, data.n + 19]))
    assert data.instructions[b["lang"][0]] == "task 0"
    assert data.instructions[b["lang"][1]].startswith(("open the top drawer", "pull the top drawer"))
    assert not b["tokens"][0, :, 24:].any() and b["tokens"][1, :, 24].sum() == 2  # cabinet body + its top joint
    assert not b["skill"][0].any() and b["skill"][1].sum() == 1
    # step 19 is the open's last: its subtask-view chunk repeats it, its task-view chunk runs on
    assert np.allclose(b["labels"][1, 1:, :6], b["labels"][1, 0, :6])
    assert not np.allclose(b["labels"][0, 1, :6], b["labels"][0, 0, :6])


def test_a_training_run_stopped_and_resumed_ends_where_an_unbroken_one_does(data, tmp_path: Path):
    cfg = LiberoTrainConfig(steps=24, batch=8, d=32, heads=2, ff=64, warmup=4, ckpt_every=5, threads=1)
    whole = train(data, cfg, 3, tmp_path / "a.pt", log=lambda m: None)
    part = train(data, cfg, 3, tmp_path / "b.pt", budget_s=0.0, log=lambda m: None)
    assert not part.done and part.step == 0
    for _ in range(50):
        part = train(data, cfg, 3, tmp_path / "b.pt", budget_s=0.05, log=lambda m: None)
        if part.done:
            break
    assert part.done and part.step == whole.step == 24
    a, b = whole.net.state_dict(), part.net.state_dict()
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert part.curve == whole.curve and whole.curve[-1] < whole.curve[0]


def test_a_checkpoint_of_another_seed_is_not_resumed(data, tmp_path: Path):
    cfg = LiberoTrainConfig(steps=6, batch=8, d=32, heads=2, ff=64, warmup=2, ckpt_every=3, threads=1)
    train(data, cfg, 1, tmp_path / "c.pt", log=lambda m: None)
    seen: list[str] = []
    other = train(data, cfg, 2, tmp_path / "c.pt", log=seen.append)
    assert other.done and any("another run" in m for m in seen)
