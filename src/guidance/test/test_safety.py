from dataclasses import replace
import math

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from guidance.renderer import ForceRenderer, RendererConfig
from guidance.safety import ForceLimiter, Ramp, SafetyChain, Watchdog

wild = st.floats(allow_nan=True, allow_infinity=True, width=64)
vec = st.lists(wild, min_size=3, max_size=3)


@settings(max_examples=300, deadline=None)
@given(force=vec, peak=st.floats(0.0, 3.3), gain_steps=st.integers(0, 50))
def test_limiter_never_exceeds_peak(force, peak, gain_steps):
    limiter = ForceLimiter(peak)
    out = limiter.limit(np.array(force), 0.001)
    assert np.all(np.isfinite(out))
    assert np.linalg.norm(out) <= peak
    chain = SafetyChain(ForceLimiter(peak), Ramp(0.01, 0.01))
    for _ in range(gain_steps):
        out = chain.step(np.array(force), True, 0.001)
        assert np.linalg.norm(out) <= peak


@settings(max_examples=150, deadline=None)
@given(
    samples=st.lists(st.tuples(vec, vec, vec, vec), min_size=1, max_size=30),
    stiffness=st.floats(0.0, 1000.0), damping=st.floats(0.0, 10.0),
    mode=st.sampled_from(['active', 'passive', 'off']),
    timing_gain=st.floats(0.0, 50.0), max_lag=st.floats(0.0, 0.1),
    integral=st.tuples(st.floats(0.0, 10000.0), st.floats(0.05, 5.0), st.floats(0.0, 3.3)),
)
def test_renderer_output_never_exceeds_limit(samples, stiffness, damping, mode, timing_gain,
                                             max_lag, integral):
    """Random (NaN, inf, huge) poses, velocities and setpoints: the force stays bounded."""
    renderer = ForceRenderer(RendererConfig(mode=mode, stiffness=stiffness, damping=damping,
                                            force_limit=3.3, ramp_in=0.0,
                                            timing_gain=timing_gain, max_lag=max_lag,
                                            integral_gain=integral[0], integral_leak=integral[1],
                                            integral_limit=integral[2]))
    t = 100.0
    for pos, vel, target, target_vel in samples:
        renderer.update_device(t, np.array(pos), np.array(vel))
        renderer.update_setpoint(t, np.array(target), np.array(target_vel))
        for _ in range(3):
            t += 0.001
            force = renderer.tick(t, 0.001)
            assert np.all(np.isfinite(force))
            assert np.linalg.norm(force) <= 3.3


def test_limiter_keeps_direction_and_small_forces():
    limiter = ForceLimiter(3.3)
    np.testing.assert_allclose(limiter.limit(np.array([1.0, -2.0, 0.5])), [1.0, -2.0, 0.5])
    out = limiter.limit(np.array([30.0, 40.0, 0.0]))
    np.testing.assert_allclose(out, [1.98, 2.64, 0.0], atol=1e-9)
    np.testing.assert_array_equal(limiter.limit(np.array([np.nan, 1.0, 0.0])), np.zeros(3))
    for cap in (5e-324, 1e-310, 1e-300):  # denormal and tiny limits terminate and hold
        assert np.linalg.norm(ForceLimiter(cap).limit(np.array([1.0, 1.0, 1.0]))) <= cap


def test_continuous_limit_bounds_rms():
    limiter = ForceLimiter(3.3, continuous=0.88, thermal_tau=1.0)
    dt = 0.001
    out = np.array([np.linalg.norm(limiter.limit(np.array([3.0, 0.0, 0.0]), dt))
                    for _ in range(20000)])
    assert out[0] == pytest.approx(3.0)  # the peak is available while cold
    rms_late = math.sqrt(np.mean(out[-5000:] ** 2))
    assert 0.8 <= rms_late <= 0.88 + 1e-9
    assert limiter.heat <= 0.88 ** 2 + 1e-9


def test_ramp_rates():
    ramp = Ramp(ramp_in=0.1, ramp_out=0.01)
    gains = [ramp.step(True, 0.001) for _ in range(150)]
    assert gains[49] == pytest.approx(0.5)
    assert gains[99] == pytest.approx(1.0)
    assert max(np.diff(gains)) <= 0.01 + 1e-12
    down = [ramp.step(False, 0.001) for _ in range(20)]
    assert down[4] == pytest.approx(0.5)
    assert down[9] == pytest.approx(0.0)


def test_watchdog_staleness():
    dog = Watchdog(0.1, required=('a', 'b'))
    assert not dog.fresh(1.0)
    dog.feed('a', 1.0)
    dog.feed('b', 1.05)
    assert dog.fresh(1.0999)
    assert not dog.fresh(1.1001)
    assert dog.fresh(1.15, ('b',))
    dog.feed('a', float('nan'))
    assert dog.age('a', 1.2) == pytest.approx(0.2)


@pytest.mark.parametrize('stale_input', ['device', 'setpoint'])
def test_force_reaches_zero_within_20ms_of_stale_input(stale_input):
    cfg = RendererConfig(mode='active', stiffness=600.0, damping=0.0, ramp_in=0.05,
                         passivity=False)
    renderer = ForceRenderer(cfg)
    dt, t0 = 0.001, 10.0
    trace = []
    for k in range(450):  # 100 Hz inputs, 1 kHz ticks, hand 5 mm off the path
        t = t0 + k * dt
        if k % 10 == 0:
            if stale_input != 'device' or k < 200:
                renderer.update_device(t, np.array([0.0, 0.0, 0.0]), np.zeros(3))
            if stale_input != 'setpoint' or k < 200:
                renderer.update_setpoint(t, np.array([0.005, 0.0, 0.0]), np.zeros(3))
        trace.append((t, float(np.linalg.norm(renderer.tick(t, dt)))))
    stale_at = t0 + 0.19 + cfg.stale_timeout  # last fresh stamp at tick 190
    fresh = [f for t, f in trace if t0 + 0.1 <= t < stale_at - 1e-6]
    after = [f for t, f in trace if t >= stale_at + 0.020]
    assert min(fresh) == pytest.approx(3.0, rel=1e-6)  # 600 N/m * 5 mm while fresh
    assert len(after) > 100
    assert max(after) == 0.0
    assert renderer.stale_outages == 1  # counted once; not at the start, before any input
    renderer.update_device(t + 0.001, np.zeros(3), np.zeros(3))
    renderer.update_setpoint(t + 0.001, np.array([0.005, 0.0, 0.0]), np.zeros(3))
    renderer.tick(t + 0.001, dt)
    renderer.tick(t + 0.2, dt)  # fresh again, then stale again
    assert renderer.stale_outages == 2


def test_parameter_change_keeps_the_inputs_fresh_and_ramps_in_again():
    cfg = RendererConfig(mode='active', stiffness=600.0, damping=0.0, ramp_in=0.05,
                         passivity=False)
    renderer = ForceRenderer(cfg)
    dt, t0 = 0.001, 10.0
    for k in range(200):  # fresh 100 Hz inputs, hand 5 mm off the path
        t = t0 + k * dt
        if k % 10 == 0:
            renderer.update_device(t, np.zeros(3), np.zeros(3))
            renderer.update_setpoint(t, np.array([0.005, 0.0, 0.0]), np.zeros(3))
        renderer.tick(t, dt)
    assert np.linalg.norm(renderer.tick(t0 + 0.2, dt)) == pytest.approx(3.0, rel=1e-6)
    renderer.apply_config(replace(cfg, stiffness=400.0))
    assert renderer.inputs_fresh(t0 + 0.2 + dt)  # before the next setpoint arrives
    first = np.linalg.norm(renderer.tick(t0 + 0.2 + dt, dt))
    assert 0.0 < first < 400.0 * 0.005  # the rebuilt ramp starts again from zero
    assert renderer.stale_outages == 0


def test_a_changed_max_extrapolation_reaches_the_setpoints_too():
    cfg = RendererConfig(mode='active', stiffness=500.0, damping=0.0, ramp_in=0.0,
                         interpolation_delay=0.0, passivity=False, max_extrapolation=0.02)
    renderer = ForceRenderer(cfg)
    renderer.apply_config(replace(cfg, max_extrapolation=0.04))
    speed = np.array([0.1, 0.0, 0.0])
    for k in range(11):  # the skill moves at 0.1 m/s along x, setpoints at 100 Hz
        renderer.update_setpoint(1.0 + 0.01 * k, speed * 0.01 * k, speed)
    last = 1.1
    # 40 ms after the last setpoint the centre has gone on 4 mm, not held after 2 mm
    renderer.update_device(last + 0.04, speed * 0.14, np.zeros(3))
    np.testing.assert_allclose(renderer.tick(last + 0.04, 0.001), np.zeros(3), atol=1e-9)


def test_passive_mode_renders_centring_without_setpoints():
    renderer = ForceRenderer(RendererConfig(mode='passive', centring_stiffness=40.0,
                                            centring_damping=0.0, centring_lag=0.1,
                                            ramp_in=0.0, passivity=False))
    t, x, speed = 5.0, 0.0, 0.05
    for k in range(1000):  # the hand moves at 50 mm/s, pose samples at 100 Hz
        if k % 10 == 0:
            renderer.update_device(t, np.array([x, 0.0, 0.0]), np.array([speed, 0.0, 0.0]))
        force = renderer.tick(t, 0.001)
        t += 0.001
        x += speed * 0.001
    assert force[0] == pytest.approx(-40.0 * speed * 0.1, rel=0.05)  # lag force opposes
    assert abs(force[1]) < 1e-12 and abs(force[2]) < 1e-12
    off = ForceRenderer(RendererConfig(mode='off', ramp_in=0.0))
    off.update_device(t, np.zeros(3), np.zeros(3))
    np.testing.assert_array_equal(off.tick(t, 0.001), np.zeros(3))


def test_bad_inputs_are_counted_and_dropped():
    renderer = ForceRenderer()
    assert not renderer.update_device(1.0, np.array([np.nan, 0, 0]), np.zeros(3))
    assert not renderer.update_device(1.0, np.array([5.0, 0, 0]), np.zeros(3))  # 5 m away
    assert not renderer.update_setpoint(1.0, np.zeros(3), np.array([np.inf, 0, 0]))
    assert renderer.rejected_inputs == 3
    np.testing.assert_array_equal(renderer.tick(1.0, 0.001), np.zeros(3))


def test_the_pose_is_extrapolated_over_its_age_at_most_pose_extrapolation():
    cfg = RendererConfig(mode='off', passivity=False, pose_extrapolation=0.01)
    renderer = ForceRenderer(cfg)
    pos, vel = np.array([0.01, 0.02, 0.03]), np.array([0.1, 0.0, -0.2])
    renderer.update_device(1.0, pos, vel)
    renderer.tick(1.004, 0.001)
    np.testing.assert_allclose(renderer.position, pos + 0.004 * vel)
    renderer.tick(1.03, 0.001)
    np.testing.assert_allclose(renderer.position, pos + 0.01 * vel)  # then held
    renderer.apply_config(replace(cfg, pose_extrapolation=0.0))
    renderer.update_device(1.03, pos, vel)
    renderer.tick(1.034, 0.001)
    np.testing.assert_array_equal(renderer.position, pos)  # the newest pose as it is
    assert renderer.guidance.max_extrapolation == cfg.max_extrapolation  # the setpoints' own
