"""Trajectory validation, resampling and atomic .npz storage."""

from pathlib import Path

import numpy as np
import pytest

from haptic_teleop.trajectory import Trajectory


def line(n: int = 11) -> Trajectory:
    t = np.linspace(0.0, 1.0, n)
    return Trajectory(t, np.column_stack([t, 2 * t, np.zeros(n)]), pen=t < 0.5)


def test_resample_is_linear_and_keeps_pen_state() -> None:
    traj = line().resample(100.0)
    assert len(traj) == 101
    np.testing.assert_allclose(traj.pos[:, 1], 2 * traj.t, atol=1e-12)
    assert traj.pen[:50].all() and not traj.pen[60:].any()


def test_finite_difference_velocity_of_a_line() -> None:
    np.testing.assert_allclose(line().with_finite_velocity().vel, [[1.0, 2.0, 0.0]] * 11)


def test_npz_round_trip(tmp_path: Path) -> None:
    original = line().with_finite_velocity()
    loaded = Trajectory.load_npz(original.save_npz(tmp_path / 'sub' / 'a.npz'))
    np.testing.assert_array_equal(loaded.pos, original.pos)
    np.testing.assert_array_equal(loaded.pen, original.pen)
    assert [p.name for p in (tmp_path / 'sub').iterdir()] == ['a.npz']


@pytest.mark.parametrize(
    ('t', 'pos', 'message'),
    [
        ([0.0, 1.0], [[0, 0, 0]], 'shape'),
        ([0.0, 0.0], [[0, 0, 0], [1, 1, 1]], 'strictly increasing'),
        ([0.0, 1.0], [[0, 0, 0], [np.nan, 1, 1]], 'NaN'),
    ],
)
def test_invalid_trajectories_are_rejected(t, pos, message) -> None:
    with pytest.raises(ValueError, match=message):
        Trajectory(t, pos)


def test_trim_rest_drops_still_head_and_tail_but_not_tremor_at_rest() -> None:
    rng = np.random.default_rng(0)
    t = np.arange(0.0, 3.0, 0.01)
    x = np.clip((t - 1.0) / 1.0, 0.0, 1.0) * 0.03  # rest 1 s, move 30 mm in 1 s, rest 1 s
    tremor = 0.0002 * np.sin(2 * np.pi * 10 * t) + rng.normal(0, 2e-5, t.size)
    traj = Trajectory(t, np.column_stack([x + tremor, tremor, np.zeros_like(t)]))
    moving = traj.trim_rest()
    assert moving.t[0] == pytest.approx(1.0, abs=0.08)
    assert moving.t[-1] == pytest.approx(2.0, abs=0.08)
    still = Trajectory(t, np.column_stack([tremor, tremor, tremor]))
    assert len(still.trim_rest()) == 1


def test_trim_rest_keeps_the_settling_after_an_overshoot() -> None:
    # A 300 mm/s stroke, then a pen lift that overshoots by 1.5 mm and settles back in 0.15 s
    # (below a tenth of the stroke's speed), then rest: the pen is slow at the overshoot's top
    # for about 20 ms only, and the tail is where it comes to rest.
    t = np.arange(0.0, 2.0, 0.01)
    x = 0.06 * np.clip(t / 0.2, 0.0, 1.0)
    lift = 0.013 * np.clip((t - 0.3) / 0.06, 0.0, 1.0)
    settle = 0.0015 * np.sin(np.pi * np.clip((t - 0.36) / 0.15, 0.0, 1.0))
    traj = Trajectory(t, np.column_stack([x, 0 * t, lift + settle]))
    moving = traj.trim_rest()
    assert moving.pos[-1, 2] == pytest.approx(0.013, abs=2e-4)
    assert 0.5 <= moving.t[-1] <= 0.6
    # a rest of any length (the old rule) stopped at the overshoot's top
    assert traj.trim_rest(hold_s=0.0).pos[-1, 2] > 0.0144


def test_trim_rest_holds_runs_at_the_ends_and_skips_short_pauses_at_the_head() -> None:
    # rest, a slow 2 mm approach (13 mm/s, under a tenth of the stroke's speed), a 90 ms
    # pause, a 30 mm stroke in 0.15 s, rest
    t = np.arange(0.0, 2.0, 0.01)
    approach = 0.002 * 0.5 * (1 - np.cos(np.pi * np.clip((t - 0.2) / 0.2, 0.0, 1.0)))
    stroke = 0.03 * 0.5 * (1 - np.cos(np.pi * np.clip((t - 0.49) / 0.15, 0.0, 1.0)))
    traj = Trajectory(t, np.column_stack([approach + stroke, 0 * t, 0 * t]))
    # the pause is no rest: the head is the rest before the approach (the old rule: the pause)
    assert traj.trim_rest().t[0] == pytest.approx(0.21, abs=0.03)
    assert traj.trim_rest(hold_s=0.0).t[0] > 0.35
    # a still run at the recording's end is a rest whatever its length (here 40 ms)
    assert traj.trim_rest().t[-1] == pytest.approx(0.71, abs=0.02)
    assert traj[0:75].trim_rest().t[-1] == pytest.approx(0.71, abs=0.02)
    # a motion whose only pauses are short keeps everything
    wave = Trajectory(t, np.column_stack([0.01 * np.sin(2 * np.pi * 2 * t), 0 * t, 0 * t]))
    assert len(wave.trim_rest()) == len(wave)
