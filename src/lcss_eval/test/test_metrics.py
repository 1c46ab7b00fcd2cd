"""Numbers of the metrics: brute-force references, tslearn cross-checks, properties."""

import itertools

from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
import numpy as np
import pytest
from tslearn.metrics import lcss as tslearn_lcss
from tslearn.metrics import lcss_path_from_metric

from lcss_eval import metrics


def brute_lcss(a, b, delta, window):
    """Eq. 5 literally: the O(n m) recursion with the per-axis test and the time window."""
    n, m = len(a), len(b)
    table = np.zeros((n + 1, m + 1), dtype=int)
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            near = np.all(np.abs(a[i - 1] - b[j - 1]) < delta)
            if near and (window is None or abs(i - j) <= window):
                table[i, j] = table[i - 1, j - 1] + 1
            else:
                table[i, j] = max(table[i - 1, j], table[i, j - 1])
    return table[n, m]


def brute_dp(a, b, frechet):
    cost = np.linalg.norm(a[:, None] - b[None], axis=2)
    n, m = cost.shape
    table = np.full((n + 1, m + 1), np.inf)
    table[0, 0] = 0.0
    for i in range(1, n + 1):
        for j in range(1, m + 1):
            best = min(table[i - 1, j], table[i, j - 1], table[i - 1, j - 1])
            c = cost[i - 1, j - 1]
            table[i, j] = max(c, best) if frechet else c + best
    return table[n, m]


def random_pairs(seed, count, longest, widest, dims):
    """``count`` random (a, b, per-axis delta, window or None) of up to ``longest`` samples."""
    rng = np.random.default_rng(seed)
    for _ in range(count):
        n, m = rng.integers(1, longest + 1, size=2)
        window = None if rng.random() < 0.3 else int(rng.integers(0, widest + 1))
        yield (rng.normal(size=(n, dims)), rng.normal(size=(m, dims)),
               rng.uniform(0.2, 1.5, size=dims), window)


def test_lcss_equals_brute_force_recursion():
    for a, b, delta, window in random_pairs(1, 150, 34, 11, 3):
        assert metrics.lcss_length(a, b, delta, window) == brute_lcss(a, b, delta, window)


def brute_losses(a, b, delta, window):
    """Count a's samples an LCSS loses and list those one leaves out, by trying all index sets."""
    def near(i, j):
        return np.all(np.abs(a[i] - b[j]) < delta) and (window is None or abs(i - j) <= window)

    for length in range(min(len(a), len(b)), 0, -1):
        held = [set(rows) for rows in itertools.combinations(range(len(a)), length)
                for cols in itertools.combinations(range(len(b)), length)
                if all(near(i, j) for i, j in zip(rows, cols))]
        if held:
            always = set.intersection(*held)
            return len(a) - length, [i for i in range(len(a)) if i not in always]
    return len(a), list(range(len(a)))


def test_lcss_unmatched_counts_the_losses_among_the_samples_some_subsequence_leaves_out():
    for a, b, delta, window in random_pairs(5, 200, 6, 3, 2):
        count, among = metrics.lcss_unmatched(a, b, delta, window)
        assert (count, among.tolist()) == brute_losses(a, b, delta, window)
        assert count == len(a) - metrics.lcss_length(a, b, delta, window)
    count, among = metrics.lcss_unmatched(np.zeros(3), np.zeros(0), 0.1)
    assert count == 3 and among.tolist() == [0, 1, 2]
    count, among = metrics.lcss_unmatched(np.zeros(0), np.zeros(4), 0.1)
    assert count == 0 and among.tolist() == []
    with pytest.raises(ValueError, match='too many'):
        metrics.lcss_unmatched(np.zeros((4000, 1)), np.zeros((3000, 1)), 0.1, 10)


def test_unmatched_expert_samples_are_where_the_candidate_left_the_letter():
    t, xyz = letter_like()
    off = xyz.copy()
    off[200:220, 2] += 0.003  # 3 mm above the letter for 20 samples (0.2 s) in the middle
    scores = metrics.score((t, xyz), (t, off))
    count, among = metrics.unmatched_expert_samples((t, xyz), (t, off))
    samples = len(metrics.resample(t, xyz, 'time', 100.0)[0])  # as the score resamples
    assert count == samples - round(scores['lcss_5'] * samples)
    assert 18 <= count <= 22
    # the lifted samples are among them; so are others of this slow letter, which a longest
    # subsequence can skip instead, matching the lifted part's neighbours up to 20 samples away
    assert set(range(200, 220)) <= set(among.tolist())
    assert len(among) < samples / 2
    assert metrics.unmatched_expert_samples((t, xyz), (t, xyz))[0] == 0


def test_lcss_matches_tslearn_in_1d_with_sakoe_chiba_window():
    # In 1-D tslearn's Euclidean eps is our per-axis delta and its Sakoe-Chiba radius is
    # Vlachos' window (equal lengths; tslearn zeroes cells outside the band, which loses
    # the running maximum when the radius is 0, so radii start at 1).
    rng = np.random.default_rng(2)
    for _ in range(100):
        n = int(rng.integers(2, 60))
        radius = int(rng.integers(1, 15))
        a, b = rng.normal(size=n), rng.normal(size=n)
        ours = metrics.lcss(a, b, 0.5, radius)
        theirs = tslearn_lcss(a, b, eps=0.5, global_constraint='sakoe_chiba',
                              sakoe_chiba_radius=radius)
        assert ours == pytest.approx(theirs, abs=1e-12)


def test_lcss_matches_tslearn_in_3d_per_axis_via_chebyshev():
    # Per-axis thresholds = Chebyshev distance <= 1 after dividing each axis by its delta.
    rng = np.random.default_rng(3)
    for _ in range(60):
        n, m = rng.integers(2, 50, size=2)
        delta = rng.uniform(0.3, 1.2, size=3)
        a, b = rng.normal(size=(n, 3)), rng.normal(size=(m, 3))
        _, theirs = lcss_path_from_metric(a / delta, b / delta, eps=1.0, metric='chebyshev')
        assert metrics.lcss(a, b, delta) == pytest.approx(theirs, abs=1e-12)


def test_lcss_window_restricts_shifted_copy():
    t = np.linspace(0.0, 2 * np.pi, 200)
    a = np.column_stack([np.sin(t), np.cos(t), 0 * t])
    b = np.roll(a, 20, axis=0)
    assert metrics.lcss(a, b, 0.01, window=25) > 0.85
    assert metrics.lcss(a, b, 0.01, window=5) < 0.2


def test_dtw_and_frechet_equal_brute_force():
    rng = np.random.default_rng(4)
    for _ in range(40):
        n, m = rng.integers(1, 30, size=2)
        a, b = rng.normal(size=(n, 3)), rng.normal(size=(m, 3))
        assert metrics.dtw(a, b) == pytest.approx(brute_dp(a, b, False), rel=1e-12)
        assert metrics.frechet(a, b) == pytest.approx(brute_dp(a, b, True), rel=1e-12)


def test_banded_dtw_is_never_below_free_dtw_and_equal_for_wide_band():
    rng = np.random.default_rng(5)
    a, b = rng.normal(size=(40, 3)), rng.normal(size=(40, 3))
    assert metrics.dtw(a, b, window=3) >= metrics.dtw(a, b) - 1e-12
    assert metrics.dtw(a, b, window=40) == pytest.approx(metrics.dtw(a, b))
    assert metrics.dtw(a, b[:30], window=5) == np.inf


def test_frechet_of_translated_copy_is_the_translation():
    a = np.column_stack([np.linspace(0, 1, 50), np.zeros(50), np.zeros(50)])
    assert metrics.frechet(a, a + [0.0, 0.003, 0.004]) == pytest.approx(0.005)
    assert metrics.endpoint_error(a, a + [0.0, 0.003, 0.004]) == pytest.approx(0.005)


def test_resample_modes():
    t = np.array([0.0, 0.5, 2.0])
    xyz = np.array([[0.0, 0, 0], [1.0, 0, 0], [1.0, 3.0, 0]])
    grid, pos = metrics.resample(t, xyz, 'time', rate_hz=2.0)
    np.testing.assert_allclose(grid, [0.0, 0.5, 1.0, 1.5, 2.0])
    np.testing.assert_allclose(pos[2], [1.0, 1.0, 0.0])
    tau, pos = metrics.resample(t, xyz, 'normalized', n=5)
    np.testing.assert_allclose(tau, np.linspace(0, 1, 5))
    np.testing.assert_allclose(pos[1], [1.0, 0.0, 0.0])
    s, pos = metrics.resample(t, xyz, 'arclength', n=5)
    np.testing.assert_allclose(s, [0.0, 1.0, 2.0, 3.0, 4.0])
    np.testing.assert_allclose(pos[2], [1.0, 1.0, 0.0])
    with pytest.raises(ValueError, match='unknown resample mode'):
        metrics.resample(t, xyz, 'bogus', n=3)


def letter_like(n=400, seed=0):
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, 4.0, n)
    xyz = np.column_stack([0.3 + 0.02 * np.sin(2.1 * t), 0.025 * np.cos(1.3 * t),
                           0.001 + 0.006 * (np.sin(3.0 * t) > 0.9)])
    return t, xyz + rng.normal(scale=1e-4, size=xyz.shape)


def test_score_protocol_numbers():
    t, xyz = letter_like()
    same = metrics.score((t, xyz), (t, xyz))
    assert same == {'lcss_5': 1.0, 'lcss_2_5': 1.0, 'dtw': 0.0, 'frechet': 0.0,
                    'endpoint_error_m': 0.0}
    # z spans 6 mm, so both thresholds on z are the 1 mm floor: 0.8 mm passes, 1.6 mm fails
    under = metrics.score((t, xyz), (t, xyz + [0.0, 0.0, 0.0008]))
    assert min(under['lcss_5'], under['lcss_2_5']) > 0.99
    over = metrics.score((t, xyz), (t, xyz + [0.0, 0.0, 0.0016]))
    assert max(over['lcss_5'], over['lcss_2_5']) < 0.05
    assert over['endpoint_error_m'] == pytest.approx(0.0016)
    assert over['frechet'] == pytest.approx(0.0016, abs=2e-4)
    # a 1.5 mm offset in x (range 40 mm): inside 5 % (2 mm), mostly outside 2.5 % (1 mm)
    shifted = metrics.score((t, xyz), (t, xyz + [0.0015, 0.0, 0.0]))
    assert shifted['lcss_5'] > 0.95
    assert shifted['lcss_2_5'] < shifted['lcss_5'] - 0.1
    # the candidate at another rate and with a time offset scores on its own clock
    t2 = np.linspace(0.0, 4.0, 333) + 10.0
    resampled = np.column_stack([np.interp(t2 - 10.0, t, xyz[:, k]) for k in range(3)])
    assert metrics.score((t, xyz), (t2, resampled))['lcss_5'] > 0.97
    # a candidate that stops after a tenth of the letter covers only a tenth of it
    assert metrics.score((t, xyz), (t[:40], xyz[:40]))['lcss_5'] == pytest.approx(0.1, abs=0.01)


def test_protocol_delta_floor_and_window():
    xyz = np.array([[0.0, 0.0, 0.0], [0.1, 0.01, 0.0]])
    np.testing.assert_allclose(metrics.protocol_delta(xyz, 0.05), [0.005, 0.001, 0.001])
    assert metrics.protocol_window(400, 0.05) == 20
    assert metrics.protocol_window(10, 0.025) == 1


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match='NaN'):
        metrics.as_txyz((np.array([0.0, 1.0]), np.array([[0, 0, 0], [np.nan, 0, 0]])))
    with pytest.raises(ValueError, match='dimension'):
        metrics.lcss_length(np.zeros((3, 3)), np.zeros((3, 2)), 0.1)
    assert metrics.lcss(np.zeros((0, 3)), np.zeros((4, 3)), 0.1) == 0.0


series = arrays(np.float64, st.tuples(st.integers(1, 25), st.just(3)),
                elements=st.floats(-1.0, 1.0, allow_nan=False))


def test_a_difference_of_exactly_delta_is_no_match_either_way_round():
    # found by the property below: in float32, centred on one side's mean and scaled by
    # 1 / delta, 0.03125 - 0 came out under delta one way round
    a, b = np.zeros((12, 3)), np.zeros((13, 3))
    b[0, 0], b[5, 0] = 1.0, 0.03125
    assert metrics.lcss_length(a, b, 0.03125) == metrics.lcss_length(b, a, 0.03125) == 11


@settings(max_examples=60, deadline=None)
@given(a=series, b=series, window=st.one_of(st.none(), st.integers(0, 30)),
       delta=st.floats(0.01, 2.0))
def test_lcss_properties(a, b, window, delta):
    value = metrics.lcss(a, b, delta, window)
    assert 0.0 <= value <= 1.0
    assert value == metrics.lcss(b, a, delta, window)
    assert metrics.lcss(a, a, delta, window) == 1.0


def test_trim_rest_keeps_the_motion_and_one_resting_sample_each_side():
    t = np.arange(0.0, 3.0, 0.01)
    x = np.clip(t - 1.0, 0.0, 1.0) * 0.03  # still 1 s, 30 mm in 1 s, still 1 s
    tt, xyz = metrics.trim_rest(t, np.column_stack([x, 0 * x, 0 * x]))
    assert tt[0] == pytest.approx(1.0, abs=0.08) and tt[-1] == pytest.approx(2.0, abs=0.08)
    still = metrics.trim_rest(t, np.zeros((t.size, 3)))
    assert len(still[0]) == 1


def test_score_ignores_how_long_the_pen_hovered_first():
    t = np.arange(0.0, 2.0, 0.01)
    path = np.column_stack([0.02 * np.sin(np.pi * t), 0.02 * np.cos(np.pi * t), 0 * t])
    hover = np.repeat(path[:1], 50, axis=0)
    late = (np.arange(250) * 0.01, np.vstack([hover, path]))
    assert metrics.score((t, path), late)['lcss_5'] > 0.97
