"""Closed-loop quality of the skill learners on the shipped expert bags (uses lcss_eval).

Lives at the root (not in src/skill_learner/test) because lcss_eval depends on skill_learner:
a test dependency the other way round would be a cycle for colcon. Both learners with their
default (time input on) configuration are trained on ``bags/expert_3_1``, and their rollouts
from the expert's start and from starts perturbed by 10 % of the letter size are scored with
the default protocol against the demo's raw positions over the span the skill learned.
"""

from pathlib import Path

import numpy as np
import pytest

from haptic_teleop.bag_io import read_trajectory
from haptic_teleop.trajectory import Trajectory
from lcss_eval.metrics import score
from skill_learner.nn import NNSkill
from skill_learner.policy import SkillPolicy, rollout
from skill_learner.svr import SVRSkill

BAGS = Path(__file__).resolve().parents[1] / 'bags'
BAG = BAGS / 'expert_3_1'
#: Measured LCSS (5 %) from the expert start: SVR 0.89, NN 0.95; floors leave a margin.
FLOORS = {'svr': 0.85, 'nn': 0.85}


@pytest.fixture(scope='module')
def demo():
    if not BAG.exists():
        pytest.skip(f'{BAG} not shipped')
    return read_trajectory(BAG)


@pytest.mark.parametrize('learner', ['svr', 'nn'])
def test_rollout_writes_the_3_from_expert_and_perturbed_starts(demo, learner):
    model = (SVRSkill(n_jobs=2) if learner == 'svr' else NNSkill()).fit([demo])
    ref = model.reference(demo)
    expert = Trajectory(np.arange(len(ref)) / model.rate_hz, ref)
    policy = SkillPolicy(model)
    rng = np.random.default_rng(7)
    starts = [ref[0]]
    for _ in range(2):
        d = rng.normal(size=3)
        starts.append(ref[0] + d / np.linalg.norm(d) * 0.1 * model.size_)
    for k, start in enumerate(starts):
        traj = rollout(policy, start)
        result = score(expert, traj)
        floor = FLOORS[learner] - (0.05 if k else 0.0)
        assert result['lcss_5'] >= floor, (k, result)
        assert np.linalg.norm(traj.pos[-1] - demo.pos[-1]) < 0.002, (k, result)
        assert traj.duration <= policy.duration + 0.011


def delayed_rollout(policy: SkillPolicy, start: np.ndarray, delay_ticks: int,
                    compensate: bool) -> Trajectory:
    """Run the closed loop with each command acting ``delay_ticks`` control periods late."""
    policy.reset()
    pos, vel = np.asarray(start, dtype=float).copy(), np.zeros(3)
    in_flight = [np.zeros(3)] * delay_ticks
    sent: list[tuple[float, np.ndarray]] = []
    ts, ps = [0.0], [pos.copy()]
    k = 0
    while not policy.finished(k * policy.dt):
        t = k * policy.dt
        # the measurement is one period old for each command still in flight
        fed = policy.lead_compensated(pos, t - delay_ticks * policy.dt - 1e-9, sent) \
            if compensate else pos
        command = policy.step(fed, vel, t)
        sent.append((t, command))
        in_flight.append(command)
        vel = in_flight.pop(0)
        pos = pos + policy.dt * vel
        k += 1
        ts.append(k * policy.dt)
        ps.append(pos.copy())
    return Trajectory(np.array(ts), np.array(ps))


def test_lead_compensation_keeps_the_svr_skill_stable_under_actuation_delay(demo):
    model = SVRSkill(n_jobs=2).fit([demo])
    ref = model.reference(demo)
    expert = Trajectory(np.arange(len(ref)) / model.rate_hz, ref)
    policy = SkillPolicy(model)
    undelayed = score(expert, delayed_rollout(policy, model.start_, 0, False))['lcss_5']
    compensated = score(expert, delayed_rollout(policy, model.start_, 2, True))['lcss_5']
    raw = score(expert, delayed_rollout(policy, model.start_, 2, False))['lcss_5']
    # measured with two periods (20 ms) of delay: 0.893 compensated, as without delay, and
    # 0.055 uncompensated (how well the skill itself writes is the test above's business)
    assert compensated >= undelayed - 0.02, (compensated, undelayed)
    assert compensated > raw + 0.2, (compensated, raw)


def test_svr_b_comes_down_to_the_paper_from_starts_above_it():
    """The SVR's 'b' brings the pen down from starts 10 % off the letter, partly above it.

    The 'b' begins with a 12 mm pen descent. At seed 3, with the augmented rows thinned
    evenly only, 9 of 40 such starts flew off the letter, z rising.
    """
    paths = [BAGS / f'expert_b_{i}' for i in (1, 2)]
    if not all(p.exists() for p in paths):
        pytest.skip('expert_b bags not shipped')
    demos = [read_trajectory(p) for p in paths]
    model = SVRSkill(n_jobs=2, seed=3).fit(demos)
    ref = model.reference(demos[0])
    expert = Trajectory(np.arange(len(ref)) / model.rate_hz, ref)
    policy = SkillPolicy(model)
    for direction in ([0.39, 0.8, 0.45], [-0.83, 0.12, 0.55], [0.0, 0.0, 1.0]):
        d = np.asarray(direction) / np.linalg.norm(direction)
        traj = rollout(policy, ref[0] + 0.1 * model.size_ * d)
        result = score(expert, traj)
        assert np.linalg.norm(traj.pos[-1] - ref[-1]) < 0.002, (direction, result)
        assert result['lcss_5'] >= 0.8, (direction, result)
