"""Property-based tests (hypothesis) of pure cores the package tests do not cover this way.

Already covered in the packages (not repeated here): ForceLimiter / ForceRenderer never above
the limit (guidance/test/test_safety.py), exact workspace inverse (haptic_teleop/test/
test_workspace.py), raw lcss in [0, 1], symmetric, 1 for identical (lcss_eval/test/
test_metrics.py). Added: the scaler round trip over random data, groups and span floors;
the reporting protocol ``score`` (1 for identical trajectories, in [0, 1]; symmetric when
the threshold is fixed, as documented for :func:`lcss`); the device stylus never applying
more than its force limit; the teleoperation command never above ``max_speed``.
"""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
import numpy as np

from haptic_teleop.stylus import StylusSim
from haptic_teleop.workspace import default_map
from haptic_teleop.workspace_mapper_node import teleop_command
from lcss_eval import metrics
from skill_learner.dataset import MinMaxScaler

finite = st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False)
#: Any finite float, up to +-1.8e308 (the node drops NaN / inf before the stylus sees them).
huge = st.floats(allow_nan=False, allow_infinity=False)


@settings(max_examples=40, deadline=None)
@given(data=arrays(np.float64, st.tuples(st.integers(1, 40), st.integers(1, 7)),
                   elements=finite),
       span_floor=st.floats(0.0, 1.0), grouped=st.booleans())
def test_scaler_round_trip_and_range(data, span_floor, grouped):
    groups = [list(range(data.shape[1]))] if grouped else []
    scaler = MinMaxScaler(span_floor=span_floor, groups=groups).fit(data)
    scaled = scaler.transform(data)
    assert np.all(scaled >= -1.0 - 1e-9) and np.all(scaled <= 1.0 + 1e-9)
    scale = np.maximum(np.abs(data).max(axis=0), 1.0)
    np.testing.assert_allclose(scaler.inverse_transform(scaled), data, rtol=0,
                               atol=1e-9 * scale.max())
    again = MinMaxScaler.from_dict(scaler.to_dict())
    np.testing.assert_array_equal(again.transform(data), scaled)


def _trajectory(draw_xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    xyz = np.cumsum(draw_xyz, axis=0) * 1e-3
    return np.arange(len(xyz)) * 0.01, xyz


steps = arrays(np.float64, st.tuples(st.integers(3, 60), st.just(3)),
               elements=st.floats(-2.0, 2.0, allow_nan=False))


@settings(max_examples=15, deadline=None)
@given(a=steps, b=steps, mode=st.sampled_from(metrics.RESAMPLE_MODES))
def test_protocol_score_is_bounded_and_one_for_identical(a, b, mode):
    expert, candidate = _trajectory(a), _trajectory(b)
    same = metrics.score(expert, expert, mode)
    assert same['lcss_5'] == 1.0 and same['lcss_2_5'] == 1.0
    assert same['dtw'] == 0.0 and same['frechet'] == 0.0
    result = metrics.score(expert, candidate, mode)
    for key in ('lcss_5', 'lcss_2_5'):
        assert 0.0 <= result[key] <= 1.0
    delta = metrics.protocol_delta(expert[1], 0.05)
    ab = metrics.lcss(expert[1], candidate[1], delta, 3)
    assert ab == metrics.lcss(candidate[1], expert[1], delta, 3)


@settings(max_examples=30, deadline=None)
@given(forces=st.lists(st.tuples(huge, huge, huge), min_size=1, max_size=40),
       limit=st.floats(0.1, 10.0))
def test_stylus_never_applies_more_than_its_force_limit(forces, limit):
    sim = StylusSim(force_limit=limit)
    for force in forces:
        before_vel = sim.vel.copy()
        sim.step(np.zeros(3), np.array(force))
        assert np.all(np.isfinite(sim.pos)) and np.all(np.isfinite(sim.vel))
        # without a hand force the velocity change is bounded by limit / mass (plus walls)
        accel = np.linalg.norm(sim.vel - before_vel) / sim.dt
        assert accel <= limit / sim.mass * (1 + 1e-9) + np.linalg.norm(before_vel) / sim.dt


vec = st.tuples(finite, finite, finite).map(np.array)


@settings(max_examples=100, deadline=None)
@given(pos=vec, vel=vec, ee=st.one_of(st.none(), vec), kp=st.floats(0.0, 200.0),
       lead=st.floats(0.0, 0.1), max_speed=st.floats(0.01, 2.0))
def test_teleop_command_is_finite_and_never_above_max_speed(pos, vel, ee, kp, lead,
                                                            max_speed):
    wmap = default_map()
    command = teleop_command(wmap, wmap.clamp_device(pos), vel, ee, kp, lead, max_speed)
    assert np.all(np.isfinite(command))
    assert np.linalg.norm(command) <= max_speed * (1 + 1e-9)
