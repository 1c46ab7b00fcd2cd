from dataclasses import replace
import math

import numpy as np
import pytest

from haptic_teleop.handwriting import (
    EXPERT_STYLE,
    GLYPHS,
    PEN_DOWN_Z,
    Segment,
    expert_trajectory,
    handwriting_trajectory,
    layout,
    novice_template,
    parse_script,
)
from haptic_teleop.workspace import default_map


def pen_down_intervals(pen: np.ndarray) -> int:
    return int(np.sum(np.diff(pen.astype(int)) == 1) + pen[0])


def test_every_digit_and_letter_has_a_script() -> None:
    for chars in ('0123456789', 'abcdefghijklmnopqrstuvwxyz', 'ABCDEFGHIJKLMNOPQRSTUVWXYZ'):
        assert set(chars) <= set(GLYPHS)


@pytest.mark.parametrize('char', sorted(GLYPHS))
def test_glyph_kinematics(char: str) -> None:
    tr = expert_trajectory(char, seed=1, rate_hz=500)
    box = default_map()
    assert np.all(box.in_device_box(tr.pos))
    assert 2.0 <= tr.duration <= 6.5
    down = tr.pos[tr.pen]
    if char.isupper() or char.isdigit() or char in 'bdfhklgjpqy':
        height = np.ptp(down[:, 1])
        assert 0.030 <= height <= 0.060, height
    assert pen_down_intervals(tr.pen) == len(parse_script(GLYPHS[char]))
    speed = np.linalg.norm(tr.vel[:, :2], axis=1)
    assert 0.02 <= speed[tr.pen].mean() <= 0.09
    assert speed.max() < 0.25
    # pen lands on the virtual plane (about -0.5 mm) and lifts about 12 mm between strokes
    assert np.median(tr.pos[tr.pen, 2]) == pytest.approx(EXPERT_STYLE.contact_z, abs=2e-4)
    assert tr.pos[:, 2].max() == pytest.approx(EXPERT_STYLE.lift_height, abs=5e-4)
    np.testing.assert_array_equal(tr.pen, tr.pos[:, 2] <= PEN_DOWN_Z)


def test_words_place_letters_side_by_side() -> None:
    word = expert_trajectory('ML', seed=1)
    assert pen_down_intervals(word.pen) == 2
    down = word.pos[word.pen]
    assert 0.050 <= np.ptp(down[:, 0]) <= 0.080  # two letters of ~0.8 and ~0.55 em
    assert abs(down[:, 0].mean()) < 0.015  # centred in the box
    m_only = expert_trajectory('M', seed=1)
    assert word.duration > m_only.duration + 1.5


def test_long_text_shrinks_to_fit_or_is_refused() -> None:
    strokes = layout('abcdef')
    points = np.array([p for st in strokes for s in st for p in (s.start, s.end)])
    assert np.ptp(points[:, 0]) <= 0.85 * 0.160 + 1e-9
    with pytest.raises(ValueError, match='too long'):
        layout('handwriting skill')


def test_bad_text_is_refused_with_reason() -> None:
    with pytest.raises(ValueError, match=r"unknown glyph\(s\) \['#', 'é'\]"):
        expert_trajectory('a#é', seed=0)
    with pytest.raises(ValueError, match='non-empty'):
        expert_trajectory('  ', seed=0)
    with pytest.raises(ValueError, match='unknown stroke command'):
        parse_script('L 0 0 Q 1 1')


def test_seeded_variability() -> None:
    a = expert_trajectory('3', seed=1)
    again = expert_trajectory('3', seed=1)
    np.testing.assert_array_equal(a.pos, again.pos)
    b = expert_trajectory('3', seed=2)
    n = min(len(a), len(b))
    gap = np.linalg.norm(a.pos[:n, :2] - b.pos[:n, :2], axis=1)
    assert 0.0003 < np.median(gap) < 0.004  # a different but similar repetition
    assert abs(a.duration - b.duration) < 0.4


def test_tremor_is_physiological() -> None:
    seed = 5
    with_tremor = handwriting_trajectory('b', seed)
    clean = handwriting_trajectory('b', seed, replace(EXPERT_STYLE, tremor_rms=0.0))
    tremor = with_tremor.pos - clean.pos
    rms = np.sqrt(np.mean(tremor[:, :2] ** 2, axis=0))
    np.testing.assert_allclose(rms, EXPERT_STYLE.tremor_rms, rtol=1e-6)
    assert np.abs(tremor).max() < 0.0006  # sub-millimetre
    spectrum = np.abs(np.fft.rfft(tremor[:, 0]))
    freqs = np.fft.rfftfreq(len(tremor), 1e-3)
    in_band = spectrum[(freqs >= 7.5) & (freqs <= 12.5)] ** 2
    assert in_band.sum() / (spectrum**2).sum() > 0.9


def test_arc_segment_is_a_circular_arc() -> None:
    seg = Segment(np.array([1.0, 0.0]), np.array([0.0, 1.0]), math.pi / 2)
    ends = seg.displacement(np.array([0.0, 0.5, 1.0])) + seg.start
    np.testing.assert_allclose(ends, [[1, 0], [math.sqrt(0.5), math.sqrt(0.5)], [0, 1]],
                               atol=1e-12)
    line = Segment(np.zeros(2), np.array([2.0, 0.0]), 0.0)
    np.testing.assert_allclose(line.displacement(np.array([0.25])), [[0.5, 0.0]])


def test_lognormal_speed_profile_stops_at_corners() -> None:
    # 'L': down the stem, a sharp corner, along the baseline: two bell-shaped speed peaks
    exact = replace(EXPERT_STYLE, tremor_rms=0.0, via_noise=0.0, scale_sd=0.0, slant_sd_deg=0.0,
                    offset_sd=0.0)
    tr = handwriting_trajectory('L', 3, exact)
    speed = np.linalg.norm(tr.vel[:, :2], axis=1)
    down = np.flatnonzero(tr.pen)
    s = speed[down[0]:down[-1]]
    corner = np.argmin(np.linalg.norm(tr.pos[down[0]:down[-1], :2]
                                      - tr.pos[down[0]:down[-1], :2].min(axis=0), axis=1))
    assert s[corner] < 0.35 * s.max()
    assert s[:corner].max() > 0.6 * s.max() and s[corner:].max() > 0.6 * s.max()
    # the stroke reaches the corner and the end of the baseline within a fraction of a mm
    strokes = layout('L')
    np.testing.assert_allclose(tr.pos[down[-1], :2], strokes[0][-1].end, atol=1e-4)


def test_novice_template_is_a_distorted_slower_plan() -> None:
    expert = expert_trajectory('b', seed=1)
    novice = novice_template('b', seed=1)
    assert novice.duration > 0.9 * expert.duration
    n = min(len(expert), len(novice))
    gap = np.linalg.norm(expert.pos[:n, :2] - novice.pos[:n, :2], axis=1)
    assert np.median(gap) > 0.002
