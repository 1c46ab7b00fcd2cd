from pathlib import Path

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from haptic_teleop.workspace import WorkspaceMap, default_map

finite = st.floats(min_value=-1.0, max_value=1.0, allow_nan=False)
scales = st.floats(min_value=0.1, max_value=5.0) | st.floats(min_value=-5.0, max_value=-0.1)
vec3 = st.tuples(finite, finite, finite)


def make_map(scale, offset) -> WorkspaceMap:
    return WorkspaceMap(scale, offset, [-0.08, -0.06, -0.035], [0.08, 0.06, 0.035])


def test_default_map_matches_contract() -> None:
    wmap = default_map()
    np.testing.assert_allclose(wmap.scale, [1, 1, 1])
    np.testing.assert_allclose(wmap.offset, [0.30, 0.0, 0.001])
    np.testing.assert_allclose(wmap.to_robot([0.0, 0.0, 0.0]), [0.30, 0.0, 0.001])
    np.testing.assert_allclose(wmap.robot_min, [0.22, -0.06, -0.034])
    np.testing.assert_allclose(wmap.robot_max, [0.38, 0.06, 0.036])


@settings(max_examples=200, deadline=None)
@given(st.tuples(scales, scales, scales), vec3, vec3)
def test_inverse_is_exact(scale, offset, point) -> None:
    wmap = make_map(scale, offset)
    np.testing.assert_allclose(wmap.to_device(wmap.to_robot(point)), point, atol=1e-12)
    np.testing.assert_allclose(wmap.to_robot(wmap.to_device(point)), point, atol=1e-12)
    np.testing.assert_allclose(
        wmap.velocity_to_device(wmap.velocity_to_robot(point)), point, atol=1e-12)


@settings(max_examples=100, deadline=None)
@given(st.tuples(scales, scales, scales), vec3, vec3, vec3)
def test_velocity_is_derivative_of_position_map(scale, offset, p, v) -> None:
    wmap = make_map(scale, offset)
    dt = 0.01
    finite_diff = (wmap.to_robot(np.add(p, np.multiply(v, dt))) - wmap.to_robot(p)) / dt
    np.testing.assert_allclose(wmap.velocity_to_robot(v), finite_diff, atol=1e-9)


def test_batch_and_clamp() -> None:
    wmap = make_map([2.0, 1.0, 0.5], [0.3, 0.0, 0.001])
    pts = np.array([[0.1, 0.0, 0.0], [0.0, -0.2, 0.01], [0.01, 0.02, 0.03]])
    np.testing.assert_allclose(wmap.to_robot(pts)[0], [0.5, 0.0, 0.001])
    np.testing.assert_array_equal(wmap.in_device_box(pts), [False, False, True])
    np.testing.assert_allclose(wmap.clamp_device(pts)[:2], [[0.08, 0.0, 0.0], [0.0, -0.06, 0.01]])
    np.testing.assert_allclose(wmap.clamp_robot([1.0, 0.0, 0.0]), [0.46, 0.0, 0.0])


def test_validation_messages(tmp_path: Path) -> None:
    wmap = default_map()
    with pytest.raises(ValueError, match='outside the box'):
        wmap.validate_device([0.0, 0.1, 0.0])
    with pytest.raises(ValueError, match='NaN'):
        wmap.validate_device([float('nan'), 0.0, 0.0])
    with pytest.raises(ValueError, match='non-zero'):
        make_map([1.0, 0.0, 1.0], [0, 0, 0])
    with pytest.raises(ValueError, match='empty'):
        WorkspaceMap([1, 1, 1], [0, 0, 0], [0, 0, 0], [1, -1, 1])
    bad = tmp_path / 'bad.yaml'
    bad.write_text('workspace_map: {scale: [1, 1]}\n')
    with pytest.raises(ValueError, match='lacks'):
        WorkspaceMap.from_yaml(bad)
    bad.write_text('workspace_map: {scale: [1, 1], offset: [0,0,0], device_min: [0,0,0],'
                   ' device_max: [1,1,1]}\n')
    with pytest.raises(ValueError, match='3 components'):
        WorkspaceMap.from_yaml(bad)


def test_yaml_round_trip(tmp_path: Path) -> None:
    import yaml

    wmap = make_map([1.5, 1.0, 2.0], [0.3, 0.01, 0.002])
    path = tmp_path / 'w.yaml'
    path.write_text(yaml.safe_dump(wmap.to_dict()))
    again = WorkspaceMap.from_yaml(path)
    np.testing.assert_allclose(again.scale, wmap.scale)
    np.testing.assert_allclose(again.offset, wmap.offset)


def test_teleop_command_feedforward_gain_lead_and_clamp() -> None:
    from haptic_teleop.workspace import teleop_command

    wmap = make_map([2.0, 1.0, 1.0], [0.3, 0.0, 0.001])
    ee = np.array([0.3, 0.0, 0.001])
    cmd = teleop_command(wmap, np.array([0.01, 0.0, 0.0]), np.array([0.0, 0.05, 0.0]), ee,
                         kp=10.0, lead_s=0.0, max_speed=1.0)
    np.testing.assert_allclose(cmd, [0.2, 0.05, 0.0])  # kp * 2 * 0.01 and mapped velocity
    led = teleop_command(wmap, np.zeros(3), np.array([0.0, 0.05, 0.0]), ee, kp=10.0,
                         lead_s=0.02, max_speed=1.0)
    np.testing.assert_allclose(led, [0.0, 0.05 + 10.0 * 0.001, 0.0])
    ff_only = teleop_command(wmap, np.zeros(3), np.array([0.01, 0.0, 0.0]), None, kp=10.0,
                             lead_s=0.0, max_speed=1.0)
    np.testing.assert_allclose(ff_only, [0.02, 0.0, 0.0])
    clamped = teleop_command(wmap, np.array([0.08, 0.0, 0.0]), np.zeros(3), ee, kp=100.0,
                             lead_s=0.0, max_speed=0.5)
    assert np.linalg.norm(clamped) == pytest.approx(0.5)
    # a device target outside the box is clamped to the box edge first
    outside = teleop_command(wmap, np.array([0.5, 0.0, 0.0]), np.zeros(3), ee, kp=1.0,
                             lead_s=0.0, max_speed=10.0)
    np.testing.assert_allclose(outside, [0.16, 0.0, 0.0])
