from __future__ import annotations

import numpy as np
import pytest

from bridge.constraints import PANDA_Q_MAX, JointSpaceCost, PandaFeasibility, path_rejection
from bridge.estimators import KNNEstimator, RankSVMEstimator, ranking_pairs
from bridge.targets import (
    AnchorWindow,
    BridgeConfig,
    build_bridge,
    build_distribution,
    expand_anchors,
    score_state,
    select_target,
)
from core.errors import InvalidInput, NoAdmissibleTarget
from core.params import ParamStore
from lab.bench.synthetic_banks import anchors_at_phase, make_bank, state_at, true_phase


@pytest.fixture(scope="module")
def bank():
    return make_bank(n_traj=20, length=60, seed=0)


@pytest.fixture(scope="module")
def anchors(bank):
    return anchors_at_phase(bank, 0.5, k=8)


def test_expansion_gives_offsets_times_dt_clipped_at_trajectory_ends() -> None:
    states = np.arange(10 * 16, dtype=float).reshape(10, 16)
    a = AnchorWindow("n", "t", states, anchor_index=1)
    b = AnchorWindow("m", "u", states, anchor_index=5)
    s, y, g, is_anchor, used = expand_anchors([a, b], l=3, dt=0.1)
    assert list(np.round(y[g == 0], 6)) == [-0.1, 0.0, 0.1, 0.2, 0.3]  # only one node before index 1
    assert list(np.round(y[g == 1], 6)) == [-0.3, -0.2, -0.1, 0.0, 0.1, 0.2, 0.3]
    assert np.array_equal(s[g == 1][3], states[5]) and is_anchor.sum() == 2 and len(used) == 2


def test_ranking_pairs_are_balanced_and_within_groups() -> None:
    z = np.array([[0.0], [1.0], [2.0], [10.0]])
    x, lab = ranking_pairs(z, np.array([0.0, 1.0, 2.0, 0.0]), np.array([0, 0, 0, 1]))
    assert len(x) == 6 and lab.sum() == 0
    assert np.all(x[lab > 0] > 0)  # "later minus earlier" is positive along this axis


@pytest.mark.parametrize("estimator", [RankSVMEstimator(), KNNEstimator()])
def test_estimator_ranks_later_states_higher_on_held_out_trajectories(bank, anchors, estimator) -> None:
    dist = build_distribution(anchors, BridgeConfig(l=6), estimator=estimator)
    held_s = np.concatenate(bank.trajectories[12:])
    held_t = np.concatenate(bank.phases[12:])
    window = np.abs(held_t - 0.5) < 0.08
    from scipy.stats import spearmanr

    rho = spearmanr(dist.score(held_s[window]), held_t[window]).statistic
    assert rho > 0.75
    before = dist.score(held_s[(held_t > 0.42) & (held_t < 0.46)]).mean()
    after = dist.score(held_s[(held_t > 0.54) & (held_t < 0.58)]).mean()
    assert before < 0 < after


def test_rank_svm_scores_anchors_at_zero_on_average(anchors) -> None:
    dist = build_distribution(anchors, BridgeConfig())
    assert abs(dist.score(dist.states[dist.is_anchor]).mean()) < 1e-9


def test_state_far_from_memory_is_outside_support(anchors) -> None:
    dist = build_distribution(anchors, BridgeConfig(epsilon=0.15))
    assert dist.support_distance(dist.states[:3]).max() == 0.0
    far = state_at(0.5, q_off=np.full(7, 0.4))
    assert dist.support_distance(far)[0] > 0.15 and not dist.in_support(far)[0]
    c = score_state(dist, far)
    assert c.verdict == "out_of_distribution" and c.normalised < np.exp(-1)
    near = score_state(dist, anchors[0].states[anchors[0].anchor_index])
    assert near.verdict == "in_distribution" and near.support_distance == 0.0 and near.normalised == 1.0


def test_bridge_target_is_supported_feasible_and_ahead(bank, anchors) -> None:
    s_t = state_at(0.2, q_off=np.full(7, 0.15))  # a previous policy left the arm off-distribution
    plan = build_bridge(anchors, s_t, BridgeConfig(seed=1))
    assert plan.support_distance <= plan.epsilon and plan.target_score >= 0
    assert plan.current_support_distance > plan.epsilon
    assert PandaFeasibility()(plan.target_state)[0] == ""
    assert true_phase(bank, plan.target_state)[0] >= 0.45
    assert plan.n_candidates == 512 + 8 * 13  # sampled + the memory states themselves
    not_path = sum(v for k, v in plan.rejected.items() if not k.startswith("path:"))
    assert not_path + plan.n_admissible == plan.n_candidates
    assert len(plan.anchors) == 8 and all(a.n_expanded == 13 for a in plan.anchors)
    assert np.allclose(plan.path[0], s_t) and np.allclose(plan.path[-1], plan.target_state)


def test_same_seed_same_target(anchors) -> None:
    s_t = state_at(0.3)
    a = build_bridge(anchors, s_t, BridgeConfig(seed=3))
    b = build_bridge(anchors, s_t, BridgeConfig(seed=3))
    assert np.array_equal(a.target_state, b.target_state)


def test_lambda_trades_progress_against_motion(anchors) -> None:
    s_t = state_at(0.35)
    results = [build_bridge(anchors, s_t, BridgeConfig(lambda_motion=lam, seed=0)) for lam in (0.0, 2.0, 5.0)]
    costs = [r.motion_cost for r in results]
    scores = [r.target_score for r in results]
    assert costs[0] > costs[1] > costs[2]
    assert scores[0] > scores[1] > scores[2] >= 0


def test_unreachable_candidates_are_rejected_by_name(anchors) -> None:
    dist = build_distribution(anchors, BridgeConfig())
    good = anchors[0].states[anchors[0].anchor_index + 2]
    beyond_joint = good.copy()
    beyond_joint[3] = PANDA_Q_MAX[3] + 0.01  # joint 4 past its limit (still within ε of memory? no matter)
    under_table = good.copy()
    under_table[9] = 0.85
    cands = np.stack([good, beyond_joint, under_table])
    plan = select_target(dist, state_at(0.45), BridgeConfig(epsilon=10.0), candidates=cands)
    assert np.array_equal(plan.target_state, good)
    assert plan.violations["feasibility:joint_limits"] == 1
    assert plan.violations["feasibility:table_clearance"] == 1


def test_no_admissible_target_reasons_are_specific(anchors) -> None:
    cfg = BridgeConfig()
    with pytest.raises(NoAdmissibleTarget, match="feasib|reach|joint"):
        build_bridge(anchors, state_at(0.3), cfg, feasibility=lambda s: np.full(len(s), "reach", dtype=object))
    dist = build_distribution(anchors, cfg)
    far = np.stack([state_at(0.5, q_off=np.full(7, 0.5 + i * 0.1)) for i in range(4)])
    with pytest.raises(NoAdmissibleTarget, match="outside the support region"):
        select_target(dist, state_at(0.3), cfg, candidates=far)
    behind = np.concatenate([a.states[a.anchor_index - 6: a.anchor_index - 2] for a in anchors])
    with pytest.raises(NoAdmissibleTarget, match="negative_score") as exc:
        select_target(dist, state_at(0.3), cfg, candidates=behind + 1e-3)  # near memory, not in it
    assert exc.value.details["rejected"]["negative_score"] == len(behind)


def test_when_the_ranking_finds_no_target_the_nearest_open_hand_memory_state_is_the_fallback(anchors) -> None:
    """Every candidate scores behind the anchors, but they are states of the next policy's memory with
    the hand open: the nearest of them is a start that policy has been in (issue 7: the nearest-state
    target was at least as good as the ranking one on every measured pair)."""
    cfg = BridgeConfig()
    dist = build_distribution(anchors, cfg)
    behind = np.concatenate([a.states[a.anchor_index - 6: a.anchor_index - 2] for a in anchors])
    s_t = state_at(0.3)
    plan = select_target(dist, s_t, cfg, candidates=behind)
    assert plan.estimator.startswith("nearest (fallback")
    nearest = behind[np.argmin(np.linalg.norm(dist.canonical(behind) - dist.canonical(s_t)[0], axis=1))]
    assert np.allclose(plan.target_state, dist.canonical(nearest[None])[0])
    assert plan.rejected["negative_score"] == len(behind)
    with pytest.raises(NoAdmissibleTarget, match="no anchor nodes"):
        build_bridge([], state_at(0.3), cfg)


def test_path_check_rejects_targets_behind_an_obstacle(anchors) -> None:
    """A scene-aware S_plan (here: a wall at x = 0) makes a target unreachable along the straight path."""
    s_t = state_at(0.3)
    s_t[7] = -0.2
    target = state_at(0.6)
    target[7] = 0.1
    target_back = state_at(0.6)
    target_back[7] = -0.1

    def wall(states: np.ndarray) -> np.ndarray:
        out = PandaFeasibility()(states)
        out[(out == "") & (np.abs(states[:, 7]) < 0.01)] = "collision"
        return out

    assert path_rejection(s_t, target, wall) == "path:collision"
    assert path_rejection(s_t, target_back, wall) == ""


def test_nearest_baseline_picks_memory_state_closest_to_current(anchors) -> None:
    s_t = state_at(0.3)
    s_t[0:7] += 0.15  # outside R_conf: inside it the baseline stays where it is
    plan = build_bridge(anchors, s_t, BridgeConfig(estimator="nearest"))
    dist = build_distribution(anchors, BridgeConfig(estimator="nearest"))
    d = np.linalg.norm(dist.states - s_t, axis=1)
    assert d.min() > dist.epsilon and plan.needed
    assert np.array_equal(plan.target_state, dist.states[int(np.argmin(d))])


def test_joint_space_cost_is_weighted_distance() -> None:
    a, b = np.zeros(16), np.zeros(16)
    b[0], b[1] = 3.0, 4.0
    assert JointSpaceCost()(a, b[None])[0] == pytest.approx(5.0)
    assert JointSpaceCost((0.0, 1.0, 1, 1, 1, 1, 1))(a, b[None])[0] == pytest.approx(4.0)


def test_config_reads_param_store_and_rejects_bad_values(tmp_path) -> None:
    params = ParamStore(tmp_path / "p.json")
    params.move("bridge.epsilon", "increase", "test")
    cfg = BridgeConfig.from_params(params)
    assert cfg.epsilon == params.get("bridge.epsilon") and cfg.estimator == "rank_svm"
    with pytest.raises(InvalidInput):
        BridgeConfig(epsilon=0.0)
    with pytest.raises(InvalidInput):
        AnchorWindow("x", "y", np.zeros((3, 16)), anchor_index=3)


def test_quaternion_sign_flip_is_not_a_distance(anchors) -> None:
    """q and −q are one orientation: a flipped sign must not push a memory state out of support."""
    dist = build_distribution(anchors, BridgeConfig())
    s = anchors[1].states[anchors[1].anchor_index].copy()
    flipped = s.copy()
    flipped[10:14] *= -1
    assert dist.support_distance(flipped)[0] == pytest.approx(dist.support_distance(s)[0], abs=1e-12)
    assert dist.score(flipped)[0] == pytest.approx(dist.score(s)[0])


# ---- the 'no bridge needed' rule and the open-hand constraint -----------------------------------
def _ahead_state(anchors, offset: int) -> np.ndarray:
    a = anchors[0]
    return a.states[a.anchor_index + offset].copy()


def test_no_bridge_when_the_current_state_is_in_support_and_ahead_of_the_anchors(anchors) -> None:
    cfg = BridgeConfig(seed=0)
    dist = build_distribution(anchors, cfg)
    s_t = _ahead_state(anchors, 4)
    assert dist.support_distance(s_t)[0] <= cfg.epsilon and dist.score(s_t)[0] >= 0  # the premise
    plan = select_target(dist, s_t, cfg)
    assert not plan.needed
    np.testing.assert_allclose(plan.target_state, dist.canonical(s_t)[0])
    assert plan.motion_cost == 0.0 and plan.n_candidates == 0


def test_a_supported_state_behind_the_anchors_still_gets_a_bridge_forward(anchors) -> None:
    cfg = BridgeConfig(seed=0)
    dist = build_distribution(anchors, cfg)
    s_t = _ahead_state(anchors, -5)
    assert dist.support_distance(s_t)[0] <= cfg.epsilon and dist.score(s_t)[0] < 0  # the premise
    plan = select_target(dist, s_t, cfg)
    assert plan.needed and plan.target_score >= 0 > plan.current_score


def test_a_state_outside_support_is_always_bridged(anchors) -> None:
    s_t = state_at(0.0)
    s_t[0:7] += 0.4
    plan = build_bridge(anchors, s_t, BridgeConfig(seed=0))
    assert plan.needed and plan.current_support_distance > plan.epsilon >= plan.support_distance


def test_nearest_baseline_stays_when_the_current_state_is_in_support(anchors) -> None:
    cfg = BridgeConfig(seed=0, estimator="nearest")
    s_t = _ahead_state(anchors, -5)  # behind, but in support: the baseline has no progress model
    assert not build_bridge(anchors, s_t, cfg).needed


def _closed_after(anchors, phase_index: int) -> list[AnchorWindow]:
    """The same windows with the hand shut from ``phase_index`` on (the policy grasped its object)."""
    out = []
    for a in anchors:
        s = a.states.copy()
        s[phase_index:, 14:16] = [0.001, -0.001]
        out.append(AnchorWindow(a.node_id, a.trajectory_id, s, a.anchor_index, a.similarity, a.policy))
    return out


def test_memory_states_with_a_closed_hand_are_never_targets(anchors) -> None:
    # the hand shuts at the anchors: every state ahead of them (the ranking model's favourites) holds something
    closed = _closed_after(anchors, anchors[0].anchor_index)
    s_t = state_at(0.0)
    s_t[0:7] += 0.3
    for estimator in ("rank_svm", "nearest"):
        plan = build_bridge(closed, s_t, BridgeConfig(seed=0, estimator=estimator))
        assert np.mean(np.abs(plan.target_state[14:16])) >= 0.02
        assert plan.rejected.get("hand_closed", 0) > 0


def test_a_region_where_the_hand_is_always_shut_has_no_target_and_says_why(anchors) -> None:
    closed = _closed_after(anchors, 0)
    s_t = state_at(0.0)
    s_t[0:7] += 0.3
    with pytest.raises(NoAdmissibleTarget) as err:
        build_bridge(closed, s_t, BridgeConfig(seed=0))
    assert "hand" in str(err.value) and err.value.details["rejected"].get("hand_closed", 0) > 0
