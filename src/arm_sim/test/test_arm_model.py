"""Numbers of the pure PyBullet writing-arm model: kinematics, tracking, limits, ink."""

import itertools
import xml.etree.ElementTree as ET

from hypothesis import given, settings
from hypothesis import strategies as st
import numpy as np
import pytest

from arm_sim.arm_model import (
    HOME_TIP,
    JOINT_NAMES,
    PAPER_TOP_Z,
    WRITING_AREA,
    ArmGeometry,
    WritingArmSim,
    damped_pinv,
    default_urdf_path,
    scale_to_limits,
)
from arm_sim.tracking import (
    circle_test_path,
    figure_three_path,
    line,
    mapped_demo_path,
    track_path,
)


@pytest.fixture(scope='module')
def sim():
    with WritingArmSim() as arm:
        yield arm


@pytest.fixture
def arm(sim):
    sim.reset()
    return sim


def vertical_error(axis: np.ndarray) -> float:
    """Angle (rad) between the pen axis and +z."""
    return float(np.arccos(np.clip(axis[2], -1.0, 1.0)))


def test_urdf_has_five_limited_joints_and_physical_inertias() -> None:
    root = ET.parse(default_urdf_path()).getroot()
    movable = [j for j in root.iter('joint') if j.get('type') == 'revolute']
    assert [j.get('name') for j in movable] == list(JOINT_NAMES)
    for joint in movable:
        limit = joint.find('limit')
        assert float(limit.get('lower')) < 0.0 < float(limit.get('upper'))
        assert 2.0 <= float(limit.get('velocity')) <= 3.0
        assert float(limit.get('effort')) > 0.0
    for link in root.iter('link'):
        inertia = link.find('inertial/inertia')
        ixx, iyy, izz = (float(inertia.get(k)) for k in ('ixx', 'iyy', 'izz'))
        assert min(ixx, iyy, izz) > 0.0
        assert ixx + iyy >= izz and iyy + izz >= ixx and izz + ixx >= iyy  # triangle rule
    geometry = ArmGeometry.from_urdf(default_urdf_path())
    assert (geometry.shoulder_height, geometry.upper_arm, geometry.forearm,
            geometry.wrist_to_tip) == pytest.approx((0.10, 0.22, 0.20, 0.12))


@pytest.mark.parametrize('z', [PAPER_TOP_Z, PAPER_TOP_Z + 0.03])
def test_forward_kinematics_reaches_writing_area_corners_with_pen_vertical(arm, z) -> None:
    (x0, x1), (y0, y1) = WRITING_AREA
    for x, y in itertools.product((x0, x1), (y0, y1)):
        q = arm.geometry.vertical_pen_ik((x, y, z))
        assert np.all(q > arm.geometry.lower) and np.all(q < arm.geometry.upper)
        state = arm.set_joint_positions(q)
        assert np.linalg.norm(state.tip_position - (x, y, z)) < 1e-6
        assert vertical_error(state.pen_axis) < 1e-6


def test_home_pose_is_lifted_over_the_writing_area_centre(arm) -> None:
    state = arm.state()
    assert np.linalg.norm(state.tip_position - HOME_TIP) < 1e-6
    assert vertical_error(state.pen_axis) < 1e-6
    assert not state.contact
    # holding still for 1 s: no sag
    for _ in range(100):
        state = arm.step([0.0, 0.0, 0.0])
    assert np.linalg.norm(state.tip_position - HOME_TIP) < 1e-5


def test_dls_reaches_the_corners_from_home(arm) -> None:
    (x0, x1), (y0, y1) = WRITING_AREA
    for corner in itertools.product((x0, x1), (y0, y1)):
        target = np.array([*corner, PAPER_TOP_Z + 0.005])
        state = arm.state()
        for _ in range(300):
            state = arm.step(5.0 * (target - state.tip_position))
        assert np.linalg.norm(state.tip_position - target) < 1e-4
        assert vertical_error(state.pen_axis) < 1e-3


def test_circle_and_lift_tracking_error_within_bounds(arm) -> None:
    path = circle_test_path(radius=0.02, speed=0.05)
    result = track_path(arm, path, kp=10.0)
    summary = result.summary()
    assert summary['rms_error_mm'] <= 1.0
    assert summary['max_error_mm'] <= 3.0
    assert result.actual[-1, 2] == pytest.approx(PAPER_TOP_Z + 0.03, abs=1e-3)  # lifted 30 mm
    assert result.contact[(result.t > 1.0) & (result.t < 3.3)].all()  # inked the whole circle
    assert vertical_error(arm.state().pen_axis) < 1e-3
    assert np.linalg.norm(arm.ink[:, :2] - [0.30, 0.0], axis=1) == pytest.approx(0.02, abs=1e-3)


def test_figure_three_tracking_error_within_bounds(arm) -> None:
    summary = track_path(arm, figure_three_path(), kp=10.0).summary()
    assert summary['rms_error_mm'] <= 1.0
    assert summary['max_error_mm'] <= 3.0


def test_expert_three_through_the_workspace_map_tracks_within_bounds(arm) -> None:
    from haptic_teleop.handwriting import expert_trajectory
    from haptic_teleop.workspace import default_map

    path = mapped_demo_path(expert_trajectory('3', seed=0), default_map())
    result = track_path(arm, path, kp=10.0)
    summary = result.summary()
    assert summary['rms_error_mm'] <= 1.0
    assert summary['max_error_mm'] <= 3.0
    assert len(arm.ink) > 100  # the letter was written


def test_joint_velocity_never_exceeds_urdf_limits_for_huge_commands() -> None:
    rng = np.random.default_rng(3)
    with WritingArmSim(max_speed=100.0) as arm:
        limits = arm.geometry.velocity
        worst = 0.0
        for _ in range(40):
            direction = rng.normal(size=3)
            command = direction / np.linalg.norm(direction) * rng.choice([1.0, 10.0, 100.0])
            for _ in range(10):
                state = arm.step(command)
                worst = max(worst, float(np.max(np.abs(state.qd) / limits)))
                assert np.all(state.q >= arm.geometry.lower - 1e-3)
                assert np.all(state.q <= arm.geometry.upper + 1e-3)
        assert 0.9 < worst <= 1.0  # the limits were reached, never exceeded


def test_speed_is_clamped_to_max_speed(arm) -> None:
    state = arm.step([10.0, 0.0, 0.0])
    state = arm.step([10.0, 0.0, 0.0])
    assert np.linalg.norm(state.tip_linear_velocity) == pytest.approx(arm.max_speed, rel=0.02)


def test_pen_pressed_into_the_paper_does_not_penetrate(arm) -> None:
    for _ in range(150):
        state = arm.step([0.0, 0.0, -0.25])
    assert state.contact
    assert state.tip_position[2] >= PAPER_TOP_Z - 1e-3
    for _ in range(100):  # dragging while pressing down
        state = arm.step([0.05, 0.02, -0.25])
        assert state.tip_position[2] >= PAPER_TOP_Z - 1e-3
    assert state.contact
    assert np.linalg.norm(state.tip_linear_velocity[:2] - [0.05, 0.02]) < 1e-3


def test_ink_only_where_the_pen_touches_the_paper(arm) -> None:
    down = PAPER_TOP_Z
    a, b = (0.25, -0.03, down), (0.35, -0.03, down)
    c, d = (0.35, 0.03, down), (0.25, 0.03, down)
    up = 0.015
    b_up, c_up = (b[0], b[1], up), (c[0], c[1], up)
    path = (line(HOME_TIP, a, 0.8).then(line(a, b, 1.5)).then(line(b, b_up, 0.4))
            .then(line(b_up, c_up, 1.0)).then(line(c_up, c, 0.4)).then(line(c, d, 1.5))
            .then(line(d, (d[0], d[1], up), 0.4)))
    result = track_path(arm, path, kp=10.0)
    ink = arm.ink
    assert len(ink) > 500  # two 100 mm strokes at <= 0.25 mm spacing
    assert np.allclose(ink[:, 2], PAPER_TOP_Z)
    # every ink point lies on one of the two pen-down strokes (the travel at x = 0.35 is in air)
    x, y = ink[:, 0], ink[:, 1]
    on_stroke = (np.abs(np.abs(y) - 0.03) < 1e-3) & (x > 0.249) & (x < 0.351)
    assert np.all(on_stroke)
    assert np.sum(ink[:, 1] < 0) > 250 and np.sum(ink[:, 1] > 0) > 250
    # contact flag agrees with the tip height
    height = result.actual[:, 2] - PAPER_TOP_Z
    assert np.all(result.contact[height > 2 * arm.contact_tolerance] == False)  # noqa: E712
    assert np.all(result.contact[height < 1e-5])


def test_reset_returns_home_and_clears_ink(arm) -> None:
    for _ in range(100):
        arm.step([0.0, 0.0, -0.05])
    for _ in range(50):
        arm.step([0.03, 0.03, -0.01])
    assert len(arm.ink) > 0
    state = arm.reset()
    assert np.linalg.norm(state.tip_position - HOME_TIP) < 1e-6
    assert len(arm.ink) == 0


def test_halt_stops_the_arm_within_one_tick(arm) -> None:
    for _ in range(20):
        arm.step([0.05, 0.0, 0.0])
    arm.halt()
    state = arm.step([0.0, 0.0, 0.0])
    assert np.linalg.norm(state.tip_linear_velocity) < 1e-4


def test_non_finite_commands_and_bad_home_are_rejected(arm) -> None:
    with pytest.raises(ValueError, match='finite'):
        arm.step([np.nan, 0.0, 0.0])
    with pytest.raises(ValueError, match='finite'):
        arm.step([0.0, np.inf])
    with pytest.raises(ValueError, match='joint limits'):
        arm.reset([0.0, 3.0, 0.0, 0.0, 0.0])
    with pytest.raises(ValueError, match='out of reach'):
        arm.geometry.vertical_pen_ik((0.8, 0.0, 0.0))


def test_helpers_limit_and_invert() -> None:
    qd = scale_to_limits(np.array([4.0, -1.0, 0.5]), np.array([2.0, 2.0, 2.0]))
    assert qd == pytest.approx([2.0, -0.5, 0.25])
    jac = np.array([[1.0, 0.0, 0.0], [0.0, 0.5, 0.0]])
    assert damped_pinv(jac, 0.02, 0.03) @ jac @ [1.0, 1.0, 0.0] == pytest.approx([1.0, 1.0, 0.0])
    singular = np.array([[1.0, 0.0], [0.0, 1e-6]])
    assert abs(damped_pinv(singular, 0.02, 0.03)[1, 1]) < 1e-2  # damped, not 1e6


@pytest.fixture(scope='module')
def fast_sim():
    with WritingArmSim(max_speed=100.0) as arm:
        yield arm


@settings(max_examples=60, deadline=None)
@given(
    x=st.floats(0.22, 0.38), y=st.floats(-0.06, 0.06), z=st.floats(0.001, 0.04),
    v=st.lists(st.floats(-100.0, 100.0), min_size=3, max_size=3),
)
def test_resolved_joint_velocities_respect_limits_everywhere(fast_sim, x, y, z, v) -> None:
    g = fast_sim.geometry
    q = g.vertical_pen_ik((x, y, z))
    fast_sim.set_joint_positions(q)
    qd = fast_sim.joint_velocities(q, np.array(v), 0.01)
    assert np.all(np.isfinite(qd))
    assert np.all(np.abs(qd) <= g.velocity * (1 + 1e-12))
    assert np.all(q + qd * 0.01 >= g.lower - 1e-9) and np.all(q + qd * 0.01 <= g.upper + 1e-9)
