"""Per-skill-family networks (model.FamilyBCNet): training on each family's demos only, the weight-file
formats (1: one net, 2: families), which net a subtask runs. Synthetic demos; no simulator."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from core.errors import InvalidInput
from policies.learned.dataset import Demos
from policies.learned.features import STATE_DIM
from policies.learned.language import embed
from policies.learned.model import (
    FAMILY_FORMAT,
    SINGLE_FORMAT,
    BCNet,
    FamilyBCNet,
    load_weights,
    save_weights,
)
from policies.learned.training import TrainConfig, evaluate_loss, train, train_families
from sim.subtasks import Subtask
from sim.types import ObjectPose, Observation

TINY = TrainConfig(steps=30, batch=32, hidden=16, layers=1)
FAMILIES = (("drawer", ("open", "close")), ("stove", ("turn_on",)))
EPISODES = [("open", "open the top drawer of the cabinet"), ("close", "close the top drawer of the cabinet"),
            ("turn_on", "turn on the stove"), ("open", "open the middle drawer of the cabinet")]


def _demos(episodes: list[tuple[str, str]] = EPISODES, steps: int = 12) -> Demos:
    rng = np.random.default_rng(0)
    n = len(episodes) * steps
    return Demos(states=rng.normal(size=(n, STATE_DIM)).astype(np.float32),
                 actions=np.clip(rng.normal(size=(n, 7)), -1, 1).astype(np.float32),
                 episode=np.repeat(np.arange(len(episodes)), steps),
                 instructions=[t for _, t in episodes], skills=[s for s, _ in episodes],
                 spec_keys=[f"{s}:{i}" for i, (s, _) in enumerate(episodes)])


def _equal(a: torch.nn.Module, b: torch.nn.Module) -> bool:
    sa, sb = a.state_dict(), b.state_dict()
    return sa.keys() == sb.keys() and all(torch.equal(sa[k], sb[k]) for k in sa)


def test_of_skills_keeps_whole_episodes_renumbered() -> None:
    d = _demos()
    part = d.of_skills(("open",))
    assert part.skills == ["open", "open"] and part.spec_keys == ["open:0", "open:3"]
    assert np.array_equal(np.unique(part.episode), [0, 1])
    assert np.array_equal(part.states, np.concatenate([d.states[:12], d.states[36:]]))


def test_each_family_net_is_the_net_trained_on_its_own_demos_alone() -> None:
    d = _demos()
    fam, curves = train_families(d, TINY, FAMILIES, seed=3)
    assert list(fam.families) == ["drawer", "stove"] and set(curves) == {"drawer", "stove"}
    alone, _ = train(d.of_skills(("open", "close")), TINY, seed=3)
    assert _equal(fam.nets["drawer"], alone)  # the stove demos changed nothing in the drawer net
    again, _ = train_families(d, TINY, FAMILIES, seed=3)
    assert _equal(fam, again)  # bit-reproducible
    other, _ = train_families(d, TINY, FAMILIES, seed=4)
    assert not _equal(fam, other)
    assert np.isfinite(evaluate_loss(fam, d))


def test_a_demo_skill_in_no_family_is_an_error_and_empty_families_are_left_out() -> None:
    with pytest.raises(InvalidInput, match="turn_on"):
        train_families(_demos(), TINY, (("drawer", ("open", "close")),), seed=0)
    fam, _ = train_families(_demos(EPISODES[:2]), TINY, FAMILIES, seed=0)
    assert list(fam.families) == ["drawer"]


def test_family_file_round_trips_and_single_net_files_keep_format_one(tmp_path: Path) -> None:
    fam, _ = train_families(_demos(), TINY, FAMILIES, seed=0)
    path = save_weights(fam, tmp_path / "fam.pt", {"policy": "x"})
    assert torch.load(path, weights_only=True)["format"] == FAMILY_FORMAT
    loaded, meta = load_weights(path)
    assert isinstance(loaded, FamilyBCNet) and meta == {"policy": "x"}
    assert loaded.families == {"drawer": ("open", "close"), "stove": ("turn_on",)}
    x, lang = torch.zeros(2, STATE_DIM), torch.from_numpy(embed("turn on the stove")).repeat(2, 1)
    with torch.no_grad():  # half-precision storage: equal up to fp16 rounding
        assert torch.allclose(loaded.nets["stove"](x, lang), fam.nets["stove"](x, lang), atol=2e-2)
    single, _ = train(_demos(), TINY, seed=0)
    p1 = save_weights(single, tmp_path / "one.pt", {})
    assert torch.load(p1, weights_only=True)["format"] == SINGLE_FORMAT
    net, _ = load_weights(p1)
    assert isinstance(net, BCNet) and net.for_skill("anything", lang[0]) is net


def test_shipped_format_one_files_still_load() -> None:
    weights = Path(__file__).resolve().parents[2] / "policies" / "weights"
    for name in ("bc_articulated", "bc_pickplace"):
        path = weights / f"{name}.pt"
        if torch.load(path, weights_only=True)["format"] == SINGLE_FORMAT:
            assert isinstance(load_weights(path)[0], BCNet)


def test_a_skill_in_no_family_runs_the_family_nearest_in_wording() -> None:
    fam, _ = train_families(_demos(), TINY, FAMILIES, seed=0)
    assert fam.family_of("close", torch.zeros(384)) == "drawer"  # listed: the words do not matter
    assert fam.family_of("turn_off", torch.from_numpy(embed("turn off the stove"))) == "stove"
    assert fam.family_of("push", torch.from_numpy(embed("push the top drawer of the cabinet shut"))) == "drawer"


def _obs() -> Observation:
    rs = np.zeros(16)
    rs[7:10] = (0.0, 0.0, 1.0)
    rs[10:14] = [0, 0, 0, 1]
    poses = {"wooden_cabinet_1": ObjectPose("wooden_cabinet_1", np.array([0.1, 0.2, 0.9]), np.array([0, 0, 0, 1.0])),
             "flat_stove_1": ObjectPose("flat_stove_1", np.array([-0.1, 0.2, 0.9]), np.array([0, 0, 0, 1.0]))}
    return Observation(step=0, robot_state=rs, perception=poses,
                       articulation={"wooden_cabinet_1_top_level": -0.1, "flat_stove_1_button": 0.0})


def test_the_policy_runs_the_net_of_the_subtasks_family(tmp_path: Path) -> None:
    from policies.learned.policy import LearnedBCPolicy

    fam, _ = train_families(_demos(), TINY, FAMILIES, seed=0)
    path = save_weights(fam, tmp_path / "fam.pt", {"max_demo_steps": 12})
    policy = LearnedBCPolicy(path, name="fam")
    obs = _obs()
    for subtask, family in ((Subtask("close", "wooden_cabinet_1_top_region"), "drawer"),
                            (Subtask("turn_on", "flat_stove_1"), "stove"),
                            (Subtask("turn_off", "flat_stove_1"), "stove")):  # no family: nearest wording
        policy.reset(subtask, obs)
        assert policy.family == family and policy._active is policy.net.nets[family]
        a = policy.act(obs)
        assert a is not None and a.shape == (7,)
    assert policy.describe()["families"] == {"drawer": ["open", "close"], "stove": ["turn_on"]}
