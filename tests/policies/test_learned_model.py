"""The learned policies' network and weight files: the skill input and its formats, and the gripper
labels' lead (no simulator, no language model)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from core.errors import InvalidInput
from lab.train.bc import chunk_labels
from lab.train.dataset import Demos
from policies.learned.model import PLAIN_FORMAT, SKILL_FORMAT, BCNet, NetConfig, load_weights, save_weights
from sim.subtasks import SKILLS

SMALL: dict[str, int] = {"state_dim": 4, "lang_dim": 6, "lang_proj": 3, "hidden": 8, "layers": 1}


def test_the_skill_one_hot_tells_open_from_close_on_the_same_input() -> None:
    torch.manual_seed(0)
    net = BCNet(NetConfig(**SMALL, skills=SKILLS))
    x, lang = torch.zeros(2, 4), torch.zeros(2, 6)
    out = net(x, lang, net.skill_onehot(["open", "close"]))
    assert not torch.equal(out[0], out[1])
    assert net.skill_onehot(["open"])[0, SKILLS.index("open")] == 1.0
    assert net.skill_onehot(["wave"]).sum() == 0.0  # outside the vocabulary: no refusal, no skill bit


def test_a_net_with_skills_needs_the_skill_input() -> None:
    net = BCNet(NetConfig(**SMALL, skills=SKILLS))
    with pytest.raises(InvalidInput, match="skill"):
        net(torch.zeros(1, 4), torch.zeros(1, 6))


def test_a_net_with_skills_round_trips_as_format_3(tmp_path: Path) -> None:
    net = BCNet(NetConfig(**SMALL, skills=("open", "close")))
    path = save_weights(net, tmp_path / "s.pt", {"policy": "x"})
    assert torch.load(path, weights_only=True)["format"] == SKILL_FORMAT
    loaded, meta = load_weights(path)
    assert loaded.cfg.skills == ("open", "close") and meta == {"policy": "x"}
    x, lang, sk = torch.randn(3, 4), torch.randn(3, 6), loaded.skill_onehot(["open", "close", "open"])
    assert torch.allclose(loaded(x, lang, sk), net.half().float()(x, lang, sk), atol=1e-6)


def test_a_net_without_skills_keeps_the_format_1_file(tmp_path: Path) -> None:
    path = save_weights(BCNet(NetConfig(**SMALL, skills=())), tmp_path / "p.pt", {})
    blob = torch.load(path, weights_only=True)
    assert blob["format"] == PLAIN_FORMAT and "skills" not in blob["config"]
    assert load_weights(path)[0].cfg.skills == ()


@pytest.mark.parametrize("fmt", [2, 99])
def test_an_unknown_format_is_refused_by_name(tmp_path: Path, fmt: int) -> None:
    path = tmp_path / "w.pt"
    torch.save({"format": fmt, "config": {}, "state_dict": {}, "meta": {}}, path)
    with pytest.raises(InvalidInput, match=f"format {fmt}, expected one of"):
        load_weights(path)


def _one_episode(grip: list[int]) -> Demos:
    n = len(grip)
    actions = np.zeros((n, 7), dtype=np.float32)
    actions[:, 6] = grip
    return Demos(states=np.zeros((n, 2), np.float32), actions=actions, episode=np.zeros(n, dtype=int),
                 instructions=["x"], skills=["open"], spec_keys=["k"])


def test_gripper_lead_closes_early_and_releases_on_time() -> None:
    grip = [-1, -1, -1, -1, 1, 1, 1, -1, -1, -1]
    d = _one_episode(grip)
    assert chunk_labels(d, 1)[:, 0, 6].tolist() == grip
    assert chunk_labels(d, 1, gripper_lead=2)[:, 0, 6].tolist() == [-1, -1, 1, 1, 1, 1, 1, -1, -1, -1]
    assert chunk_labels(d, 2, gripper_lead=2)[:, 1, 6].tolist() == [-1, 1, 1, 1, 1, 1, -1, -1, -1, -1]


def test_gripper_lead_stops_at_the_episode_end() -> None:
    two = Demos.concat([_one_episode([-1, -1, -1]), _one_episode([1, 1, 1])])
    assert chunk_labels(two, 1, gripper_lead=2)[:, 0, 6].tolist() == [-1, -1, -1, 1, 1, 1]
