"""Human handwriting kinematics: stroke scripts for digits and Latin letters, sigma-lognormal.

Each glyph is a script of pen-down strokes in font units (baseline y = 0, cap height 1,
x-height 0.55, descender -0.35). A stroke is a chain of line and elliptic-arc segments.
Every segment becomes one sigma-lognormal component of Plamondon's kinematic theory
(Plamondon 1995; O'Reilly and Plamondon 2009): a circular-arc displacement whose progress
follows a lognormal cumulative profile. Overlapping components give the smooth, bell-shaped
speed profiles of real handwriting; corners get less overlap (near stops). Between strokes
the pen lifts (minimum-jerk in z), travels and lands again. Repetitions vary with the seed
(via-point noise, scale, slant, timing) and carry sub-millimetre 8-12 Hz physiological tremor.

Positions are in the device (omni) frame: letters in the x-y plane (up = +y), the pen is
down on the virtual plane z = 0 (``PEN_DOWN_Z``).
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from scipy.special import erf

from haptic_teleop.trajectory import Trajectory
from haptic_teleop.workspace import default_map

#: The pen counts as touching the virtual writing plane at or below this device z (m).
PEN_DOWN_Z = 0.001

# Stroke scripts. Strokes are separated by '|'. Commands: 'L x y' (the first command of a
# stroke places the pen), 'A cx cy rx ry a0 a1' (elliptic arc from angle a0 to a1 in degrees,
# counter-clockwise when a1 > a0; a line joins the current point to the arc's start).
GLYPHS: dict[str, str] = {
    '0': 'A .3 .5 .3 .5 90 450',
    '1': 'L .1 .8 L .35 1 L .35 0',
    '2': 'A .32 .72 .27 .28 160 -40 L .02 0 L .62 0',
    '3': 'A .3 .76 .26 .24 150 -90 A .3 .26 .3 .26 90 -150',
    '4': 'L .45 1 L 0 .3 L .65 .3 | L .48 .65 L .48 0',
    '5': 'L .55 1 L .12 1 L .06 .45 A .32 .3 .3 .3 150 -150',
    '6': 'A .6 .4 .55 .6 100 185 A .32 .3 .28 .3 180 540',
    '7': 'L .02 1 L .62 1 L .22 0',
    '8': 'A .3 .76 .24 .24 30 270 A .3 .26 .3 .26 90 -270 A .3 .76 .24 .24 -90 30',
    '9': 'A .3 .72 .26 .28 10 370 L .52 0',
    'A': 'L 0 0 L .35 1 L .7 0 | L .14 .4 L .56 .4',
    'B': 'L .05 1 L .05 0 | L .05 1 L .3 1 A .3 .76 .22 .24 90 -90 L .05 .52 '
         'L .34 .52 A .34 .26 .26 .26 90 -90 L .05 0',
    'C': 'A .4 .5 .38 .5 45 315',
    'D': 'L .05 1 L .05 0 | L .05 1 L .25 1 A .25 .5 .4 .5 90 -90 L .05 0',
    'E': 'L .6 1 L .05 1 L .05 0 L .6 0 | L .05 .52 L .48 .52',
    'F': 'L .6 1 L .05 1 L .05 0 | L .05 .52 L .45 .52',
    'G': 'A .4 .5 .38 .5 45 340 L .76 .45 L .46 .45',
    'H': 'L .05 1 L .05 0 | L .65 1 L .65 0 | L .05 .52 L .65 .52',
    'I': 'L .1 1 L .5 1 | L .3 1 L .3 0 | L .1 0 L .5 0',
    'J': 'L .55 1 L .55 .28 A .3 .28 .25 .28 0 -160',
    'K': 'L .05 1 L .05 0 | L .62 1 L .05 .4 | L .22 .55 L .65 0',
    'L': 'L .05 1 L .05 0 L .58 0',
    'M': 'L .05 0 L .05 1 L .42 .3 L .79 1 L .79 0',
    'N': 'L .05 0 L .05 1 L .65 0 L .65 1',
    'O': 'A .4 .5 .38 .5 90 450',
    'P': 'L .05 0 L .05 1 L .32 1 A .32 .75 .25 .25 90 -90 L .05 .5',
    'Q': 'A .4 .5 .38 .5 90 450 | L .45 .25 L .8 -.05',
    'R': 'L .05 0 L .05 1 L .32 1 A .32 .75 .25 .25 90 -90 L .05 .5 L .3 .5 L .65 0',
    'S': 'A .32 .75 .26 .25 30 270 A .32 .25 .3 .25 90 -150',
    'T': 'L .02 1 L .68 1 | L .35 1 L .35 0',
    'U': 'L .05 1 L .05 .3 A .35 .3 .3 .3 180 360 L .65 1',
    'V': 'L 0 1 L .34 0 L .68 1',
    'W': 'L 0 1 L .22 0 L .45 .7 L .68 0 L .9 1',
    'X': 'L .02 1 L .62 0 | L .62 1 L .02 0',
    'Y': 'L 0 1 L .33 .5 | L .66 1 L .33 .5 L .33 0',
    'Z': 'L .02 1 L .62 1 L .02 0 L .64 0',
    'a': 'A .27 .27 .25 .27 30 390 L .52 .55 L .52 0',
    'b': 'L .05 1 L .06 .2 A .3 .27 .25 .27 -164 190',
    'c': 'A .27 .27 .25 .27 40 320',
    'd': 'A .27 .27 .25 .27 30 390 L .53 1 L .53 0',
    'e': 'L .04 .28 L .51 .28 A .27 .28 .24 .27 0 315',
    'f': 'A .45 .85 .15 .15 30 180 L .3 0 | L .1 .55 L .5 .55',
    'g': 'A .27 .27 .25 .27 30 390 L .52 .55 L .52 -.15 A .27 -.15 .25 .2 0 -160',
    'h': 'L .05 1 L .05 0 L .05 .3 A .3 .3 .25 .25 180 0 L .55 0',
    'i': 'L .1 .55 L .1 0 | L .1 .78 L .1 .74',
    'j': 'L .3 .55 L .3 -.15 A .1 -.15 .2 .2 0 -160 | L .3 .78 L .3 .74',
    'k': 'L .05 1 L .05 0 | L .45 .55 L .05 .22 L .48 0',
    'l': 'L .1 1 L .1 .08 A .2 .08 .1 .08 180 300',
    'm': 'L .05 .55 L .05 0 L .05 .3 A .24 .33 .19 .22 180 0 L .43 0 L .43 .3 '
         'A .62 .33 .19 .22 180 0 L .81 0',
    'n': 'L .05 .55 L .05 0 L .05 .3 A .29 .3 .24 .25 180 0 L .53 0',
    'o': 'A .27 .27 .25 .27 90 450',
    'p': 'L .05 .55 L .05 -.35 L .05 .3 A .3 .27 .25 .27 173 -180',
    'q': 'A .27 .27 .25 .27 30 390 L .52 .55 L .52 -.35',
    'r': 'L .05 .55 L .05 0 L .05 .3 A .3 .3 .25 .22 180 60',
    's': 'A .22 .41 .18 .14 30 270 A .22 .14 .2 .13 90 -150',
    't': 'L .25 .85 L .25 .08 A .4 .08 .15 .08 180 300 | L .05 .55 L .48 .55',
    'u': 'L .05 .55 L .05 .25 A .29 .25 .24 .25 180 360 L .53 .55 L .53 0',
    'v': 'L 0 .55 L .26 0 L .52 .55',
    'w': 'L 0 .55 L .18 0 L .36 .4 L .54 0 L .72 .55',
    'x': 'L .02 .55 L .5 0 | L .5 .55 L .02 0',
    'y': 'L 0 .55 L .27 .05 | L .54 .55 L .27 0 L .12 -.35',
    'z': 'L .02 .55 L .5 .55 L .02 0 L .52 0',
}

#: Horizontal gap between letters and the width of a space, in font units.
LETTER_GAP = 0.18
SPACE_WIDTH = 0.45
#: Letters must not shrink below this cap height when a long word is fitted into the box (m).
MIN_CAP_HEIGHT = 0.025


@dataclass(frozen=True)
class Segment:
    """One sigma-lognormal component: chord from ``start`` to ``end``, turning ``bulge`` rad."""

    start: np.ndarray
    end: np.ndarray
    bulge: float

    @property
    def chord(self) -> float:
        """Straight-line length (font units or m)."""
        return float(np.linalg.norm(self.end - self.start))

    @property
    def chord_angle(self) -> float:
        """Direction of the chord (rad)."""
        d = self.end - self.start
        return math.atan2(d[1], d[0])

    def displacement(self, progress: np.ndarray) -> np.ndarray:
        """Displacement (K, 2) along the circular arc after ``progress`` in [0, 1] (K,)."""
        progress = np.asarray(progress, dtype=float)
        delta = self.bulge
        if abs(delta) < 1e-6:
            return np.outer(progress, self.end - self.start)
        theta_s = self.chord_angle - delta / 2.0
        arc = self.chord * (delta / 2.0) / math.sin(delta / 2.0)
        phi = theta_s + delta * progress
        return (arc / delta) * np.column_stack(
            [np.sin(phi) - math.sin(theta_s), math.cos(theta_s) - np.cos(phi)]
        )


def _tangent_angle(rx: float, ry: float, angle: float, direction: float) -> float:
    return math.atan2(ry * math.cos(angle) * direction, -rx * math.sin(angle) * direction)


def _arc_segments(args: list[float], max_span_deg: float = 50.0) -> list[Segment]:
    cx, cy, rx, ry, a0, a1 = args
    count = max(1, math.ceil(abs(a1 - a0) / max_span_deg))
    angles = np.radians(np.linspace(a0, a1, count + 1))
    direction = 1.0 if a1 > a0 else -1.0
    points = [np.array([cx + rx * math.cos(a), cy + ry * math.sin(a)]) for a in angles]
    segments = []
    for k in range(count):
        turn = (_tangent_angle(rx, ry, angles[k + 1], direction)
                - _tangent_angle(rx, ry, angles[k], direction))
        turn = (turn + math.pi) % (2.0 * math.pi) - math.pi
        segments.append(Segment(points[k], points[k + 1], turn))
    return segments


def parse_script(script: str) -> list[list[Segment]]:
    """Strokes (lists of segments, font units) of a glyph script; see :data:`GLYPHS`."""
    strokes: list[list[Segment]] = []
    for text in script.split('|'):
        tokens = text.split()
        current: np.ndarray | None = None
        segments: list[Segment] = []
        i = 0
        while i < len(tokens):
            command = tokens[i]
            width = {'L': 2, 'A': 6}.get(command)
            if width is None:
                raise ValueError(f'unknown stroke command {command!r} in {script!r}')
            args = [float(v) for v in tokens[i + 1:i + 1 + width]]
            if len(args) != width:
                raise ValueError(f'command {command!r} needs {width} numbers in {script!r}')
            i += 1 + width
            if command == 'L':
                point = np.array(args)
                if current is not None and np.linalg.norm(point - current) > 0.015:
                    segments.append(Segment(current, point, 0.0))
                current = point
                continue
            arc = _arc_segments(args)
            if current is not None and np.linalg.norm(arc[0].start - current) > 0.015:
                segments.append(Segment(current, arc[0].start, 0.0))
            segments.extend(arc)
            current = arc[-1].end
        if not segments:
            raise ValueError(f'stroke without movement in {script!r}')
        strokes.append(segments)
    return strokes


@dataclass(frozen=True)
class HandStyle:
    """How a writer's hand varies and moves (all lengths in m, times in s)."""

    cap_height: float = 0.045
    via_noise: float = 0.0004
    warp: float = 0.0
    scale_sd: float = 0.02
    slant_sd_deg: float = 1.5
    offset_sd: float = 0.0005
    speed: float = 1.0
    speed_sd: float = 0.04
    base_time: float = 0.30
    mu_sd: float = 0.04
    sigma: float = 0.28
    sigma_sd: float = 0.02
    spacing_sd: float = 0.05
    tremor_rms: float = 0.00015
    tremor_band_hz: tuple[float, float] = (8.0, 12.0)
    lift_height: float = 0.012
    contact_z: float = -0.0002

    def __post_init__(self) -> None:
        if not 0.02 <= self.cap_height <= 0.1:
            raise ValueError(f'cap_height {self.cap_height} m outside 0.02..0.1')
        if self.speed <= 0.0 or self.base_time <= 0.0 or self.sigma <= 0.0:
            raise ValueError('speed, base_time and sigma must be positive')


#: A practised writer: small variability, physiological tremor of about 0.15 mm RMS.
EXPERT_STYLE = HandStyle()

#: A beginner's internal template: distorted shape, slower and uneven timing, more tremor.
NOVICE_STYLE = HandStyle(
    via_noise=0.0008, warp=0.0015, scale_sd=0.03, slant_sd_deg=3.0, offset_sd=0.001,
    speed=0.95, speed_sd=0.04, mu_sd=0.06, sigma=0.32, sigma_sd=0.05, spacing_sd=0.1,
    tremor_rms=0.0003,
)


def check_text(text: str) -> str:
    """Return ``text`` if every character has a stroke script, else raise ValueError."""
    if not isinstance(text, str) or not text.strip():
        raise ValueError('glyph text must be a non-empty string')
    unknown = sorted({c for c in text if c not in GLYPHS and c != ' '})
    if unknown:
        raise ValueError(
            f'unknown glyph(s) {unknown} in {text!r}; known: {"".join(sorted(GLYPHS))}'
        )
    return text


def layout(text: str, cap_height: float = EXPERT_STYLE.cap_height) -> list[list[Segment]]:
    """Strokes of ``text`` in the device frame (m), letters side by side, centred in the box.

    Long texts are shrunk to fit the device box; below ``MIN_CAP_HEIGHT`` they are rejected.
    """
    check_text(text)
    strokes: list[list[Segment]] = []
    cursor = 0.0
    for char in text:
        if char == ' ':
            cursor += SPACE_WIDTH
            continue
        glyph = parse_script(GLYPHS[char])
        for stroke in glyph:
            strokes.append([Segment(s.start + [cursor, 0.0], s.end + [cursor, 0.0], s.bulge)
                            for s in stroke])
        cursor += max(max(s.start[0], s.end[0]) for st in glyph for s in st) + LETTER_GAP
    points = np.array([p for st in strokes for s in st for p in (s.start, s.end)])
    low, high = points.min(axis=0), points.max(axis=0)
    box = default_map()
    room = (box.device_max[:2] - box.device_min[:2]) * np.array([0.85, 0.8])
    scale = min(cap_height, *(room / np.maximum(high - low, 1e-9)))
    if scale < MIN_CAP_HEIGHT:
        raise ValueError(f'text {text!r} is too long to write in the device workspace')
    centre = (low + high) / 2.0
    return [[Segment((s.start - centre) * scale, (s.end - centre) * scale, s.bulge)
             for s in stroke] for stroke in strokes]


def _min_jerk(tau: np.ndarray) -> np.ndarray:
    tau = np.clip(tau, 0.0, 1.0)
    return tau**3 * (10.0 - 15.0 * tau + 6.0 * tau**2)


def _lognormal_cdf(t: np.ndarray, t0: float, mu: float, sigma: float) -> np.ndarray:
    out = np.zeros_like(t)
    after = t > t0
    out[after] = 0.5 * (1.0 + erf((np.log(t[after] - t0) - mu) / (sigma * math.sqrt(2.0))))
    return out


def _perturb(strokes: list[list[Segment]], style: HandStyle,
             rng: np.random.Generator) -> list[list[Segment]]:
    """Scale, slant, shift and jitter the via points of laid-out strokes."""
    scale = 1.0 + style.scale_sd * rng.standard_normal()
    shear = math.tan(math.radians(style.slant_sd_deg * rng.standard_normal()))
    shift = style.offset_sd * rng.standard_normal(2)
    # a smooth random warp of the plane (shape distortion of a beginner's mental template)
    freq = rng.uniform(15.0, 45.0, size=(2, 2))
    phase = rng.uniform(0.0, 2.0 * math.pi, size=(2, 2))

    def move(p: np.ndarray) -> np.ndarray:
        q = np.array([p[0] + shear * p[1], p[1]]) * scale + shift
        warp = [math.sin(freq[k, 0] * p[0] + phase[k, 0]) * math.sin(freq[k, 1] * p[1]
                                                                        + phase[k, 1])
                for k in range(2)]
        return q + style.warp * np.asarray(warp)

    out = []
    for stroke in strokes:
        points = [move(stroke[0].start)] + [move(s.end) for s in stroke]
        points = [p + style.via_noise * rng.standard_normal(2) for p in points]
        out.append([Segment(points[k], points[k + 1], s.bulge) for k, s in enumerate(stroke)])
    return out


def _stroke_xy(stroke: list[Segment], style: HandStyle, rng: np.random.Generator,
               speed: float, rate_hz: float) -> np.ndarray:
    """Sample one pen-down stroke (K, 2) at ``rate_hz`` as a sum of lognormal components."""
    t0s, mus, sigmas = [], [], []
    t0 = 0.0
    previous_exit = None
    for seg in stroke:
        size = max(seg.chord * max(1.0, abs(seg.bulge) / (2.0 * math.sin(abs(seg.bulge) / 2.0)
                                                          + 1e-12)), 1e-4)
        scale_time = style.base_time * (size / 0.02) ** 0.5 / speed
        mu = math.log(float(np.clip(scale_time, 0.06, 0.8))) + style.mu_sd * rng.standard_normal()
        sigma = max(0.12, style.sigma + style.sigma_sd * rng.standard_normal())
        entry = seg.chord_angle - seg.bulge / 2.0
        if previous_exit is not None:
            turn = abs((entry - previous_exit + math.pi) % (2.0 * math.pi) - math.pi)
            gap = (0.9 + 1.1 * turn / math.pi) * math.exp(mus[-1])
            t0 += max(0.02, gap * (1.0 + style.spacing_sd * rng.standard_normal()))
        previous_exit = seg.chord_angle + seg.bulge / 2.0
        t0s.append(t0)
        mus.append(mu)
        sigmas.append(sigma)
    end = max(t + math.exp(m + 3.0 * s) for t, m, s in zip(t0s, mus, sigmas))
    t = np.arange(int(math.ceil(end * rate_hz)) + 1) / rate_hz
    xy = np.tile(stroke[0].start, (t.size, 1))
    for seg, t0, mu, sigma in zip(stroke, t0s, mus, sigmas):
        xy = xy + seg.displacement(_lognormal_cdf(t, t0, mu, sigma))
    return xy


def _pen_move(a: np.ndarray, b: np.ndarray, up: bool, down: bool, duration: float,
              lift: float, contact: float, rate_hz: float) -> np.ndarray:
    """Pen-up transfer (K, 3) from ``a`` to ``b`` (xy), lifting and/or landing in z."""
    count = max(2, int(round(duration * rate_hz)))
    tau = np.arange(1, count + 1) / count
    xy = a + np.outer(_min_jerk((tau - 0.1) / 0.8), b - a)
    z = np.full(count, lift)
    if up:
        z = z - (lift - contact) * (1.0 - _min_jerk(tau / 0.4))
    if down:
        z = z - (lift - contact) * _min_jerk((tau - 0.6) / 0.4)
    return np.column_stack([xy, z])


def _tremor(count: int, style: HandStyle, rng: np.random.Generator, rate_hz: float) -> np.ndarray:
    """Physiological tremor (count, 3): a few 8-12 Hz sinusoids, slowly modulated."""
    t = np.arange(count) / rate_hz
    out = np.zeros((count, 3))
    low, high = style.tremor_band_hz
    for axis, gain in enumerate((1.0, 1.0, 0.4)):
        signal = np.zeros(count)
        for _ in range(3):
            freq = rng.uniform(low, high)
            envelope = 1.0 + 0.4 * np.sin(2.0 * math.pi * rng.uniform(0.2, 0.8) * t
                                          + rng.uniform(0.0, 2.0 * math.pi))
            signal += envelope * np.sin(2.0 * math.pi * freq * t + rng.uniform(0, 2 * math.pi))
        rms = float(np.sqrt(np.mean(signal**2))) or 1.0
        out[:, axis] = gain * style.tremor_rms * signal / rms
    return out


def handwriting_trajectory(text: str, seed: int, style: HandStyle = EXPERT_STYLE,
                           rate_hz: float = 1000.0) -> Trajectory:
    """Pen tip trajectory (device frame) of a hand with ``style`` writing ``text``.

    Starts hovering ``style.lift_height`` above the first stroke, ends hovering above the
    last one; ``pen`` is True where z <= :data:`PEN_DOWN_Z`. Deterministic for a seed.
    """
    if rate_hz < 100.0:
        raise ValueError('rate_hz must be at least 100')
    rng = np.random.default_rng(seed)
    strokes = _perturb(layout(text, style.cap_height), style, rng)
    speed = style.speed * max(0.5, 1.0 + style.speed_sd * rng.standard_normal())
    lift, contact = style.lift_height, style.contact_z
    first = strokes[0][0].start
    hold = np.tile([*first, lift], (int(0.15 * rate_hz), 1))
    parts = [hold, _pen_move(first, first, False, True, 0.5 / speed, lift, contact, rate_hz)]
    for k, stroke in enumerate(strokes):
        xy = _stroke_xy(stroke, style, rng, speed, rate_hz)
        parts.append(np.column_stack([xy, np.full(len(xy), contact)]))
        end = xy[-1]
        if k + 1 < len(strokes):
            target = strokes[k + 1][0].start
            gap = float(np.clip(0.4 + 5.0 * np.linalg.norm(target - end), 0.4, 1.0)) / speed
            parts.append(_pen_move(end, target, True, True, gap, lift, contact, rate_hz))
        else:
            parts.append(_pen_move(end, end, True, False, 0.5 / speed, lift, contact, rate_hz))
            parts.append(np.tile([*end, lift], (int(0.15 * rate_hz), 1)))
    pos = np.concatenate(parts)
    pos = pos + _tremor(len(pos), style, rng, rate_hz)
    t = np.arange(len(pos)) / rate_hz
    return Trajectory(t, pos, np.gradient(pos, t, axis=0), pos[:, 2] <= PEN_DOWN_Z)


def expert_trajectory(text: str, seed: int, rate_hz: float = 1000.0) -> Trajectory:
    """Plan an expert writing ``text`` (device frame, with pen state); see EXPERT_STYLE."""
    return handwriting_trajectory(text, seed, EXPERT_STYLE, rate_hz)


def novice_template(text: str, seed: int, rate_hz: float = 1000.0,
                    style: HandStyle = NOVICE_STYLE) -> Trajectory:
    """Plan a beginner's imperfect version of ``text`` (what a novice hand tries to do)."""
    return handwriting_trajectory(text, seed + 7919, style, rate_hz)
