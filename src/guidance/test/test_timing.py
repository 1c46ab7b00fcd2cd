import dataclasses

import numpy as np
import pytest

from guidance.renderer import ForceRenderer, RendererConfig
from guidance.timing import AdaptiveTiming

SPEED = 0.1  # m/s along x


def straight(s: float) -> tuple[np.ndarray, np.ndarray]:
    """Return the centre and its velocity at ``s`` on a path along x at SPEED."""
    return np.array([SPEED * s, 0.0, 0.0]), np.array([SPEED, 0.0, 0.0])


def run(timing: AdaptiveTiming, times: np.ndarray, stylus) -> np.ndarray:
    """Field times returned for each stream time; ``stylus(t, s)`` is the stylus position."""
    out, s = [], times[0]
    for t in times:
        s = timing.advance(t, stylus(t, s), straight)
        out.append(s)
    return np.array(out)


def test_disabled_timing_is_the_stream_time():
    for gain, lag in ((0.0, 0.2), (5.0, 0.0)):
        timing = AdaptiveTiming(gain, lag)
        assert not timing.enabled
        assert timing.advance(1.234, np.array([9.0, 9.0, 9.0]), straight) == 1.234


def test_a_stylus_on_the_centre_keeps_the_stream_time():
    times = np.arange(0.0, 1.0, 0.001)
    field = run(AdaptiveTiming(5.0, 0.2), times, lambda t, s: straight(s)[0])
    np.testing.assert_allclose(field, times, atol=1e-12)


def test_the_centre_waits_for_a_resting_stylus_then_trails_by_max_lag():
    timing = AdaptiveTiming(5.0, 0.2)
    times = np.arange(0.0, 1.0005, 0.001)
    field = run(timing, times, lambda t, s: np.zeros(3))
    # ds/dt = 1 - 5 s until the lead clips at -0.1 s (t = ln 2 / 5), then 0.5 until the lag
    # reaches 0.2 s (t = 0.461 s), then the stream time minus 0.2 s.
    knee = np.log(2.0) / 5.0
    assert field[100] == pytest.approx(0.2 * (1.0 - np.exp(-0.5)), abs=5e-4)
    assert field[300] == pytest.approx(0.1 + 0.5 * (0.3 - knee), abs=5e-4)
    np.testing.assert_allclose(field[470:], times[470:] - 0.2, atol=1e-12)
    assert timing.lag == pytest.approx(0.2)


def test_a_leading_stylus_never_moves_the_centre_ahead_of_the_stream():
    times = np.arange(0.0, 0.5, 0.001)
    field = run(AdaptiveTiming(50.0, 0.2), times, lambda t, s: straight(t + 0.05)[0])
    np.testing.assert_allclose(field, times, atol=1e-12)


def test_the_centre_catches_up_with_a_stylus_that_catches_up():
    timing = AdaptiveTiming(5.0, 0.2)
    run(timing, np.arange(0.0, 1.0, 0.001), lambda t, s: np.zeros(3))
    assert timing.lag == pytest.approx(0.2)
    # the stylus jumps to the stream's point: the lag falls at 0.5 s/s to 0.1 s, then decays
    # with a time constant of 1/gain = 0.2 s
    lags = []
    for t in np.arange(1.0, 2.5, 0.001):
        timing.advance(t, straight(t)[0], straight)
        lags.append(timing.lag)
    assert lags[200] == pytest.approx(0.1, abs=2e-3)
    assert lags[600] == pytest.approx(0.1 * np.exp(-2.0), abs=2e-3)
    assert lags[-1] < 1e-3


def test_a_slow_path_keeps_time_and_a_late_tick_loses_none():
    timing = AdaptiveTiming(5.0, 0.2, min_speed=0.2)  # the path's 0.1 m/s counts as resting
    field = run(timing, np.arange(0.0, 0.5, 0.001), lambda t, s: np.zeros(3))
    np.testing.assert_allclose(field, np.arange(0.0, 0.5, 0.001), atol=1e-12)
    timing = AdaptiveTiming(5.0, 0.2)
    timing.advance(0.0, np.zeros(3), straight)
    # the stylus on the centre it had: rate 1 over the whole 50 ms since the last tick
    assert timing.advance(0.05, np.zeros(3), straight) == pytest.approx(0.05)


def test_reset_restarts_at_the_stream_time_and_bad_arguments_are_refused():
    timing = AdaptiveTiming(5.0, 0.2)
    run(timing, np.arange(0.0, 1.0, 0.001), lambda t, s: np.zeros(3))
    timing.reset()
    assert timing.lag == 0.0
    assert timing.advance(7.0, np.zeros(3), straight) == 7.0
    for args in ((-1.0, 0.2), (5.0, -0.1), (5.0, 0.2, 0.0), (float('nan'), 0.2)):
        with pytest.raises(ValueError):
            AdaptiveTiming(*args)


def test_renderer_waits_for_a_resting_stylus_and_a_new_run_restarts_the_timing():
    config = RendererConfig(stiffness=50.0, damping=0.0, ramp_in=0.0, passivity=False,
                            interpolation_delay=0.0, timing_gain=5.0, max_lag=0.2)
    timed = ForceRenderer(config)
    indexed = ForceRenderer(dataclasses.replace(config, timing_gain=0.0))
    for k in range(600):
        now = k * 0.001
        for renderer in (timed, indexed):
            if k % 10 == 0:
                renderer.update_setpoint(now, straight(now)[0], straight(now)[1])
            renderer.update_device(now, np.zeros(3), np.zeros(3))
            force = renderer.tick(now, 0.001)
            if renderer is timed:
                timed_force = force
    assert timed.timing.lag == pytest.approx(0.2)
    # K (c - x): the centre at 0.599 - 0.2 s against 0.599 s of the stream
    assert timed_force[0] == pytest.approx(50.0 * SPEED * 0.399, rel=1e-6)
    assert indexed.force[0] == pytest.approx(50.0 * SPEED * 0.599, rel=1e-6)
    # the device goes stale while the skill streams on: the wait is forgotten, no force
    for k in range(600, 800):
        now = k * 0.001
        if k % 10 == 0:
            timed.update_setpoint(now, straight(now)[0], straight(now)[1])
        timed_force = timed.tick(now, 0.001)
    assert timed.timing.lag == 0.0
    np.testing.assert_array_equal(timed_force, np.zeros(3))
    # the skill starts again after a gap: the centre keeps the new run's time
    timed.update_setpoint(2.0, straight(0.0)[0], straight(0.0)[1])
    assert timed.timing.lag == 0.0
    timed.update_device(2.0, np.zeros(3), np.zeros(3))
    timed.tick(2.0, 0.001)
    assert timed.timing.lag == 0.0
