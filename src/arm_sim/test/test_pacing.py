"""The real-time pacer keeps simulated time equal to wall time in whole physics steps."""

import numpy as np
import pytest

from arm_sim.pacing import RealTimePacer


def test_jittery_ticks_average_to_wall_time() -> None:
    pacer = RealTimePacer(period=0.01, quantum=0.001)
    rng = np.random.default_rng(1)
    walls = 100.0 + np.cumsum(0.01 + rng.uniform(-0.003, 0.003, size=1000))
    steps = np.array([pacer.advance(wall) for wall in walls])
    assert np.allclose(np.round(steps / 0.001), steps / 0.001)  # whole physics steps
    assert set(np.round(steps * 1e3).astype(int)) <= set(range(4, 17))
    # simulated time tracks the wall clock (the first tick stands for the period before it)
    simulated_span = steps.sum() - steps[0]
    assert simulated_span == pytest.approx(walls[-1] - walls[0], abs=0.0006)
    assert pacer.stalls == 0


def test_a_stall_drops_the_lost_time_instead_of_racing() -> None:
    pacer = RealTimePacer(period=0.01, quantum=0.001, max_catch_up=0.1)
    assert pacer.advance(0.0) == pytest.approx(0.01)
    assert pacer.advance(0.01) == pytest.approx(0.01)
    assert pacer.advance(0.06) == pytest.approx(0.05)  # catches up a 50 ms hiccup
    assert pacer.advance(1.06) == pytest.approx(0.01)  # 1 s stall: dropped
    assert pacer.stalls == 1 and pacer.dropped_s == pytest.approx(0.99)
    assert pacer.advance(1.07) == pytest.approx(0.01)  # back in step


def test_bad_periods_are_rejected() -> None:
    with pytest.raises(ValueError):
        RealTimePacer(period=0.01, quantum=0.02)
