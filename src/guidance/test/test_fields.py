import numpy as np
import pytest

from guidance.fields import CentringField, GuidanceField, LeakyIntegral, spring_damper
from guidance.renderer import ForceRenderer, RendererConfig


def test_spring_damper_form_and_deadband():
    f = spring_damper(np.array([0.01, 0, 0]), np.array([0, 0.1, 0]), np.zeros(3),
                      np.array([0, 0.05, 0]), stiffness=300.0, damping=2.0)
    np.testing.assert_allclose(f, [3.0, 0.1, 0.0])
    f = spring_damper(np.array([0.004, 0, 0]), np.zeros(3), np.zeros(3), np.zeros(3),
                      300.0, 0.0, deadband=0.001)
    np.testing.assert_allclose(f, [0.9, 0, 0])  # 300 N/m * (4 - 1) mm
    inside = spring_damper(np.array([0.0005, 0, 0]), np.zeros(3), np.zeros(3), np.zeros(3),
                           300.0, 0.0, deadband=0.001)
    np.testing.assert_array_equal(inside, np.zeros(3))


def test_guidance_interpolates_100hz_setpoints_smoothly():
    field = GuidanceField(stiffness=100.0, damping=0.0, max_extrapolation=0.02, buffer_size=200)
    t = np.arange(0.0, 1.0, 0.01)
    pos = np.column_stack([0.02 * np.sin(2 * np.pi * t), 0.01 * t, 0 * t])
    vel = np.column_stack([0.04 * np.pi * np.cos(2 * np.pi * t), 0.01 + 0 * t, 0 * t])
    for row in zip(t, pos, vel):
        assert field.add_setpoint(*row)
    fine = np.arange(0.0, 0.99, 0.001)
    centres = np.array([field.centre(s)[0] for s in fine])
    exact = np.column_stack([0.02 * np.sin(2 * np.pi * fine), 0.01 * fine, 0 * fine])
    assert np.max(np.abs(centres - exact)) < 2e-7  # Hermite: O(h^4) error, far below 1 um
    # on a setpoint exactly, and force = K (c - x)
    np.testing.assert_allclose(field.force(0.5, np.zeros(3), vel[50] * 0), 100.0 * pos[50],
                               atol=1e-12)


def test_guidance_extrapolates_then_holds_and_rejects_bad_setpoints():
    field = GuidanceField(max_extrapolation=0.02)
    assert not field.has_setpoints
    np.testing.assert_array_equal(field.force(0.0, np.zeros(3), np.zeros(3)), np.zeros(3))
    field.add_setpoint(1.0, np.zeros(3), np.array([0.1, 0, 0]))
    assert not field.add_setpoint(0.5, np.ones(3))  # out of order
    assert not field.add_setpoint(2.0, np.array([np.nan, 0, 0]))
    c, v = field.centre(1.01)
    np.testing.assert_allclose(c, [0.001, 0, 0])
    np.testing.assert_allclose(v, [0.1, 0, 0])
    c, v = field.centre(5.0)
    np.testing.assert_allclose(c, [0.002, 0, 0])  # held after 20 ms of extrapolation
    np.testing.assert_array_equal(v, np.zeros(3))
    with pytest.raises(ValueError):
        GuidanceField(stiffness=-1.0)


def test_set_path_matches_incremental_setpoints():
    t = np.linspace(0, 1, 11)
    pos = np.column_stack([t, t ** 2, 0 * t]) * 0.01
    a = GuidanceField()
    a.set_path(t, pos)
    b = GuidanceField(buffer_size=100)
    for row in zip(t, pos, np.gradient(pos, t, axis=0)):
        b.add_setpoint(*row)
    for s in (0.05, 0.33, 0.71):
        np.testing.assert_allclose(a.centre(s)[0], b.centre(s)[0])


def test_centring_follows_hand_and_vanishes_at_rest():
    field = CentringField(stiffness=40.0, damping=0.0, lag=0.1, max_offset=0.01)
    dt = 0.001
    x = np.zeros(3)
    f = field.force(dt, x, np.zeros(3))
    np.testing.assert_array_equal(f, np.zeros(3))
    speed = 0.05
    for _ in range(1000):  # 1 s at constant speed: steady-state lag = speed * lag = 5 mm
        x = x + np.array([speed * dt, 0, 0])
        f = field.force(dt, x, np.array([speed, 0, 0]))
    assert f[0] == pytest.approx(-40.0 * speed * 0.1, rel=0.02)  # opposes the motion
    for _ in range(1000):  # hand rests: the centre catches up, the force decays to zero
        f = field.force(dt, x, np.zeros(3))
    assert np.linalg.norm(f) < 1e-4
    np.testing.assert_allclose(field.centre, x, atol=1e-5)


def test_centring_force_bounded_by_max_offset():
    field = CentringField(stiffness=40.0, damping=0.0, lag=1.0, max_offset=0.005)
    field.force(0.001, np.zeros(3), np.zeros(3))
    f = field.force(0.001, np.array([0.05, 0, 0]), np.zeros(3))  # a 5 cm jump
    assert np.linalg.norm(f) == pytest.approx(40.0 * 0.005)


def test_guidance_figure_speed_classes_and_png(tmp_path):
    from guidance.visualize import plot_guidance, speed_classes
    from haptic_teleop.trajectory import Trajectory

    np.testing.assert_array_equal(speed_classes(np.array([0.0, 0.3, 0.5, 0.9, 1.2]), 0.9),
                                  [0, 0, 1, 2, 2])
    t = np.linspace(0.0, 2.0, 201)
    pos = np.column_stack([0.02 * np.cos(np.pi * t), 0.02 * np.sin(np.pi * t), 0 * t])
    out = plot_guidance(Trajectory(t, pos, pen=np.ones(len(t), bool)), tmp_path / 'f.png')
    data = out.read_bytes()
    assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 10_000
    assert [p.name for p in tmp_path.iterdir()] == ['f.png']  # no temporary left behind


def test_leaky_integral_steady_state_step_response_and_limit():
    integral = LeakyIntegral(gain=3500.0, leak=0.5, limit=1.5)
    error = np.array([0.0, 0.0, 0.0002])
    for _ in range(500):  # 0.5 s of 1 ms steps: one leak time constant, exactly
        force = integral.step(error, 0.001)
    np.testing.assert_allclose(force, 3500.0 * 0.5 * error * (1.0 - np.exp(-1.0)), rtol=1e-9)
    for _ in range(10000):  # steady state: the DC stiffness is gain * leak
        force = integral.step(error, 0.001)
    np.testing.assert_allclose(force, [0.0, 0.0, 0.35], rtol=1e-6)
    for _ in range(5000):  # a large error: the norm stops at the limit, direction kept
        force = integral.step(np.array([0.003, 0.004, 0.0]), 0.001)
    np.testing.assert_allclose(force, [0.9, 1.2, 0.0], atol=1e-9)
    integral.reset()
    np.testing.assert_array_equal(integral.force, np.zeros(3))
    assert not LeakyIntegral(0.0).enabled and not LeakyIntegral(10.0, limit=0.0).enabled
    for args in ((-1.0, 0.5, 1.0), (1.0, 0.0, 1.0), (1.0, 0.5, -1.0), (1.0, np.inf, 1.0),
                 (np.inf, 0.5, 1.0), (np.nan, 0.5, 1.0)):
        with pytest.raises(ValueError):
            LeakyIntegral(*args)
    integral.step(np.array([np.nan, 0.0, 0.0]), 0.001)  # a bad error does not stay in it
    np.testing.assert_array_equal(integral.force, np.zeros(3))


def test_renderer_integral_removes_a_steady_offset_and_resets_when_stale():
    config = RendererConfig(stiffness=100.0, damping=0.0, ramp_in=0.0, passivity=False,
                            interpolation_delay=0.0, integral_gain=400.0, integral_leak=0.5,
                            integral_limit=1.5)
    renderer = ForceRenderer(config)
    for k in range(3000):  # a resting setpoint 5 mm away in x, the stylus held still
        now = k * 0.001
        if k % 10 == 0:
            renderer.update_setpoint(now, np.array([0.005, 0.0, 0.0]), np.zeros(3))
        renderer.update_device(now, np.zeros(3), np.zeros(3))
        force = renderer.tick(now, 0.001)
    # spring 100 N/m x 5 mm plus the integral's 400 x 0.5 x 5 mm, 2.999 s = 6 leak times in
    assert force[0] == pytest.approx(0.5 + 1.0 * (1.0 - np.exp(-2.999 / 0.5)), abs=2e-3)
    assert renderer.integral.force[0] > 0.99
    for k in range(3500, 3530):  # the setpoints go stale, the device streams on
        renderer.update_device(k * 0.001, np.zeros(3), np.zeros(3))
        force = renderer.tick(k * 0.001, 0.001)
    np.testing.assert_array_equal(renderer.integral.force, np.zeros(3))
    np.testing.assert_array_equal(force, np.zeros(3))
