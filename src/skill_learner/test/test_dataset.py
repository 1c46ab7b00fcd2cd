"""Dataset building: resampling, trimming, features, augmentation, scaler and bad input."""

import json

import numpy as np
import pytest

from haptic_teleop.trajectory import Trajectory
from skill_learner.dataset import (
    AugmentConfig,
    MinMaxScaler,
    aligned_time,
    build_dataset,
    end_of_motion,
    prepare_demo,
)


class Raw:
    """A Trajectory-like object that may hold NaN (Trajectory itself rejects them)."""

    def __init__(self, t, pos):
        self.t, self.pos = np.asarray(t, float), np.asarray(pos, float)


def line_demo(rest_s: float = 0.5, move_s: float = 1.0, rate: float = 250.0) -> Trajectory:
    t = np.arange(int((2 * rest_s + move_s) * rate) + 1) / rate
    s = np.clip((t - rest_s) / move_s, 0.0, 1.0)
    u = 10 * s**3 - 15 * s**4 + 6 * s**5
    pos = np.column_stack([0.3 + 0.04 * u, 0.01 * u, np.full_like(u, 0.001)])
    return Trajectory(t, pos)


def test_scaler_round_trip_and_range():
    rng = np.random.default_rng(0)
    data = rng.normal(size=(200, 4)) * [1.0, 10.0, 0.001, 5.0] + [0.0, 3.0, 1.0, -2.0]
    scaler = MinMaxScaler().fit(data)
    scaled = scaler.transform(data)
    assert np.allclose(scaled.min(0), -1.0) and np.allclose(scaled.max(0), 1.0)
    assert np.allclose(scaler.inverse_transform(scaled), data, atol=1e-12)
    again = MinMaxScaler.from_dict(scaler.to_dict())
    assert np.allclose(again.transform(data), scaled, atol=1e-15)


def test_scaler_span_floor_keeps_flat_axis_small():
    data = np.column_stack([np.linspace(0, 1, 50), np.linspace(0, 0.01, 50)])
    scaled = MinMaxScaler(span_floor=0.5, groups=[[0, 1]]).fit(data).transform(data)
    assert np.allclose(scaled[:, 0][[0, -1]], [-1, 1])
    assert np.isclose(np.ptp(scaled[:, 1]), 2.0 * 0.01 / 0.5)  # span floored to 0.5


def test_prepare_demo_trims_rest_and_resamples():
    p = prepare_demo(line_demo(), rate_hz=100.0, rest_speed=0.002)
    assert np.allclose(p[0], [0.3, 0.0, 0.001], atol=1e-4)
    assert np.allclose(p[-1], [0.34, 0.01, 0.001], atol=1e-4)
    assert 80 <= len(p) <= 105  # 1 s of motion at 100 Hz, minus the nearly still ends


def test_features_integrate_back_to_the_demo():
    cfg = AugmentConfig(copies=0, hold_s=0.0, smooth_s=0.0)
    data = build_dataset([line_demo()], cfg)
    p = prepare_demo(line_demo(), 100.0, 0.002, 0.0, cfg.rest_radius)
    assert data.X.shape == (len(p) - 1, 7)
    assert np.allclose(data.X[0, 3:6], 0.0)
    integrated = p[0] + np.cumsum(data.Y, axis=0) / 100.0
    assert np.allclose(integrated, p[1:], atol=1e-12)
    assert np.allclose(data.X[1:, 3:6], data.Y[:-1])
    assert np.isclose(data.X[-1, 6], (len(p) - 2) / (len(p) - 1))


def test_rest_radius_trims_the_hesitation_before_the_stroke():
    t = np.arange(200) * 0.01
    wobble = 4e-4 * np.sin(2 * np.pi * 5.0 * t) * (t < 0.5)  # 0.4 mm tremor, 5 Hz, 0.5 s
    x = 0.3 + wobble + np.clip(t - 0.5, 0.0, 1.0) * 0.04
    demo = Raw(t, np.column_stack([x, np.zeros_like(t), np.full_like(t, 0.001)]))
    kept = prepare_demo(demo, 100.0, 0.002)
    trimmed = prepare_demo(demo, 100.0, 0.002, 0.0, 0.001)
    assert len(trimmed) <= 115 < len(kept) - 30  # 1 s of motion; the trembling is dropped
    assert np.linalg.norm(trimmed[1] - trimmed[0]) > 1e-4  # moves at once
    raw = prepare_demo(demo, 100.0, 0.002, 0.05, 0.001, unsmoothed=True)
    smooth = prepare_demo(demo, 100.0, 0.002, 0.05, 0.001)
    assert raw.shape == smooth.shape and not np.allclose(raw, smooth)


def test_a_twitch_of_the_resting_hand_after_the_stroke_is_not_motion():
    t = np.arange(300) * 0.01
    x = 0.3 + np.clip(t - 0.5, 0.0, 1.0) * 0.04  # the stroke ends at 1.5 s
    twitch = 4e-4 * np.clip((t - 2.0) / 0.06, 0.0, 1.0)  # 0.4 mm at 2.0 s (bags: 0.2 mm)
    demo = Raw(t, np.column_stack([x + twitch, np.zeros_like(t), np.full_like(t, 0.001)]))
    kept = prepare_demo(demo, 100.0, 0.002)
    trimmed = prepare_demo(demo, 100.0, 0.002, 0.0, 0.001)
    assert len(kept) > 150  # the speed rule alone takes the twitch, 0.5 s after, for motion
    assert len(trimmed) <= 115  # 1 s of motion and its settling
    assert np.allclose(trimmed[-1], [0.34, 0.0, 0.001], atol=2e-5)  # where the hand rested
    moved = Raw(t, demo.pos + np.column_stack([4 * twitch, 0 * t, 0 * t]))  # a 2 mm stroke
    assert len(prepare_demo(moved, 100.0, 0.002, 0.0, 0.001)) > 150


def test_end_of_motion_keeps_the_settling_and_a_stroke_after_rest():
    span = np.zeros((40, 3))
    span[:10, 0] = np.linspace(0.0, 0.01, 10)  # the stroke: steps 0-8
    span[10:, 0] = 0.01
    span[11, 0] = span[12:, 0] = 0.0103  # settling at once: steps 10-11, 0.3 mm
    span[25:, 0] = 0.0108  # a 0.5 mm twitch after 13 still steps (11-23): step 24
    moving = np.flatnonzero(np.linalg.norm(np.diff(span, axis=0), axis=1) > 1e-5)
    assert list(moving) == [*range(9), 10, 24]
    assert end_of_motion(span, moving, 1e-3, 10) == 12  # settling kept, twitch dropped
    assert end_of_motion(span, moving, 1e-3, 13) == 12  # a rest of exactly min_rest
    assert end_of_motion(span, moving, 1e-3, 14) == 26  # too short a rest: kept
    assert end_of_motion(span, moving, 5e-4 + 1e-12, 10) == 12  # a reach of the radius
    assert end_of_motion(span, moving, 4e-4, 10) == 26  # reaches beyond the radius: kept


def test_end_of_motion_keeps_a_stroke_made_of_small_moves_after_rest():
    span = np.zeros((60, 3))
    span[:10, 0] = np.linspace(0.0, 0.01, 10)  # the stroke: steps 0-8
    span[10:, 0] = 0.01
    for k, at in enumerate(range(21, 60, 12)):  # 0.8 mm moves, each after 11 still steps
        span[at:, 0] = 0.01 + 8e-4 * (k + 1)
    moving = np.flatnonzero(np.linalg.norm(np.diff(span, axis=0), axis=1) > 1e-5)
    assert list(moving) == [*range(9), 20, 32, 44, 56]
    # only the last move stays within 1 mm of where the hand rested before it
    assert end_of_motion(span, moving, 1e-3, 10) == 46


def test_scaler_weights_stretch_a_column():
    data = np.column_stack([np.linspace(0, 1, 11), np.linspace(0, 2, 11)])
    scaler = MinMaxScaler(weights=[1.0, 5.0]).fit(data)
    scaled = scaler.transform(data)
    assert np.allclose(scaled[[0, -1], 1], [-5.0, 5.0]) and np.allclose(np.ptp(scaled[:, 0]), 2)
    again = MinMaxScaler.from_dict(json.loads(json.dumps(scaler.to_dict())))
    assert np.allclose(again.inverse_transform(scaled), data)


def test_augmented_targets_correct_toward_the_demo():
    cfg = AugmentConfig(copies=2, gain=8.0, hold_s=0.0, smooth_s=0.0, use_time=False)
    data = build_dataset([line_demo()], cfg)
    n = data.n_demo_samples
    assert data.X.shape == (3 * n, 6)
    dp = data.X[n:2 * n, :3] - data.X[:n, :3]
    assert np.allclose(data.Y[n:2 * n], data.Y[:n] - 8.0 * dp)
    assert np.std(dp) > 0.0


def test_time_noise_moves_samples_along_their_own_demo():
    cfg = AugmentConfig(copies=1, gain=10.0, pos_noise=0.0, time_noise=0.1, vel_noise=0.0,
                        smooth_s=0.0)
    demos = [line_demo(), Raw(line_demo().t, line_demo().pos + [0.0, 0.0, 0.05])]
    data = build_dataset(demos, cfg)
    n = data.n_demo_samples
    moved, orig = data.X[n:, :3], data.X[:n, :3]
    dist = np.linalg.norm(moved[:, None, :] - orig[None, :, :], axis=2).min(axis=1)
    assert np.max(dist) < 1e-12  # every shifted position is a demo position...
    assert np.mean(np.linalg.norm(moved - orig, axis=1) > 1e-6) > 0.5  # ...mostly another one
    assert np.all(np.abs(moved[:, 2] - orig[:, 2]) < 1e-9)  # of the same demo (z offset)
    assert np.allclose(data.Y[n:], data.Y[:n] - 10.0 * (moved - orig))
    assert np.allclose(data.X[n:, 6], data.X[:n, 6])  # the clock is not shifted


@pytest.mark.parametrize(('demo', 'message'), [
    (Raw([], np.zeros((0, 3))), 'empty'),
    (Raw([0.0], [[0.3, 0.0, 0.0]]), '1 sample'),
    (Raw([0.0, 0.01, 0.02], [[0.3, 0, 0], [np.nan, 0, 0], [0.31, 0, 0]]), 'NaN'),
    (Raw(np.arange(5) * 0.01, np.column_stack([np.arange(5) * 1e-3, np.zeros(5), np.zeros(5)])),
     'moving samples'),
    (Raw(np.arange(100) * 0.01, np.zeros((100, 3)) + 0.3), 'never moves'),
])
def test_bad_demos_raise_clear_errors(demo, message):
    with pytest.raises(ValueError, match=message):
        build_dataset([demo], AugmentConfig())


def test_no_demos_raise():
    with pytest.raises(ValueError, match='no demos'):
        build_dataset([], AugmentConfig())


def test_aligned_time_maps_a_slower_demo_onto_the_reference_clock():
    s = np.linspace(0.0, 1.0, 101)
    reference = np.column_stack([np.sin(3 * s), np.cos(2 * s), s])
    slow = np.sqrt(np.linspace(0.0, 1.0, 161))  # same path, slow at first, then fast
    demo = np.column_stack([np.sin(3 * slow), np.cos(2 * slow), slow])
    tau = aligned_time(reference, demo)
    assert tau[0] < 0.03 and tau[-1] == 1.0 and np.all(np.diff(tau) >= 0.0)
    assert np.max(np.abs(tau - slow)) < 0.02  # the demo's own progress along the path


def test_two_demos_take_the_reference_demos_duration_and_clock():
    """The time input of every demo is on the first demo's clock, so is the duration."""
    config = AugmentConfig(copies=0, hold_s=0.1)
    data = build_dataset([line_demo(move_s=1.0), line_demo(move_s=1.5)], config)
    reference = prepare_demo(line_demo(move_s=1.0), config.rate_hz, config.rest_speed,
                             config.smooth_s, config.rest_radius)
    assert data.duration == pytest.approx((len(reference) - 1) / config.rate_hz)
    hold_tau = data.X[data.X[:, 6] > 1.0, 6]
    steps = np.rint((hold_tau - 1.0) * (len(reference) - 1))
    assert np.allclose(hold_tau, 1.0 + steps / (len(reference) - 1))  # one tick each


def test_sample_time_restarts_with_each_demo_and_follows_the_copies():
    config = AugmentConfig(copies=2, hold_s=0.05)
    data = build_dataset([line_demo(move_s=1.0), line_demo(move_s=1.5)], config)
    n = data.n_demo_samples
    assert data.sample_time.shape == (3 * n,)
    first = data.sample_time[:n]
    restarts = np.flatnonzero(np.diff(first) < 0) + 1
    assert first[0] == 0.0 and restarts.size == 1 and first[restarts[0]] == 0.0
    assert np.allclose(np.diff(first[:restarts[0]]), 1.0 / config.rate_hz)
    assert np.array_equal(data.sample_time[n:2 * n], first)
