"""Guidance-trajectory figure in the style of the paper's Fig. 10 (PNG, matplotlib Agg).

Arrows show the change of the guidance centre over ``stride`` successive setpoints (100 Hz),
so their length is proportional to the centre's speed; colour
classes the speed: blue slow, green modest, red fast (thirds of the peak pen-down speed).
Pen-up moves are drawn faint. The novice's guided stylus path can be overlaid.
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path
import sys
import tempfile

import matplotlib

matplotlib.use('Agg')
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from haptic_teleop.trajectory import Trajectory  # noqa: E402

SPEED_COLOURS = ('tab:blue', 'tab:green', 'tab:red')


def speed_classes(speed: np.ndarray, reference: float) -> np.ndarray:
    """Class 0 (slow), 1 (modest) or 2 (fast) of each speed, in thirds of ``reference``."""
    if reference <= 0.0:
        return np.zeros(len(speed), dtype=int)
    return np.clip((3.0 * np.asarray(speed) / reference).astype(int), 0, 2)


def plot_guidance(target: Trajectory, path: str | os.PathLike, felt: Trajectory | None = None,
                  stride: int = 4, title: str = 'Guidance field centre') -> Path:
    """Write the figure for ``target`` (device frame) to ``path`` atomically; return it."""
    centres = target.resample(100.0)
    pos = centres.pos * 1000.0  # mm
    stride = max(1, int(stride))
    index = np.arange(0, len(pos) - stride, stride)
    step = pos[index + stride] - pos[index]  # change of the centre over ``stride`` setpoints
    speed = np.linalg.norm(step, axis=1) / (10.0 * stride)  # mm per 10 ms -> m/s
    pen = centres.pen[index] if centres.pen is not None else np.ones(len(index), dtype=bool)
    reference = float(np.max(speed[pen])) if np.any(pen) else float(np.max(speed, initial=0.0))
    classes = speed_classes(speed, reference)
    fig, ax = plt.subplots(figsize=(6.0, 7.0), dpi=120)
    if felt is not None:
        ax.plot(felt.pos[:, 0] * 1000.0, felt.pos[:, 1] * 1000.0, color='0.6', lw=0.8,
                label='guided novice (stylus)')
    ax.plot(pos[:, 0], pos[:, 1], color='k', lw=0.4, alpha=0.5, label='guidance centre')
    for cls, colour in enumerate(SPEED_COLOURS):
        for down, alpha in ((True, 1.0), (False, 0.2)):
            sel = np.flatnonzero((classes == cls) & (pen == down))
            if len(sel) == 0:
                continue
            label = None
            if down:
                low, high = cls * reference / 3.0, (cls + 1) * reference / 3.0
                label = f'{("slow", "modest", "fast")[cls]} {low:.2f}-{high:.2f} m/s'
            ax.quiver(pos[index[sel], 0], pos[index[sel], 1], step[sel, 0], step[sel, 1],
                      color=colour, alpha=alpha, angles='xy', scale_units='xy', scale=1.0,
                      width=0.005, headwidth=3.0, headlength=3.5, headaxislength=3.0,
                      label=label)
    ax.set_aspect('equal')
    ax.set_xlabel('device x (mm)')
    ax.set_ylabel('device y (mm)')
    ax.set_title(title)
    ax.legend(loc='best', fontsize=8)
    ax.grid(alpha=0.3)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(suffix='.png', dir=path.parent)
    os.close(fd)
    try:
        fig.savefig(tmp, format='png', bbox_inches='tight')
        os.replace(tmp, path)
    finally:
        plt.close(fig)
        if os.path.exists(tmp):
            os.unlink(tmp)
    return path


def main(argv: list[str] | None = None) -> int:
    """Console script ``guidance_figure``: Fig. 10-style plot of an expert glyph's guidance."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument('--text', default='b', help='glyph or word to guide (default b)')
    parser.add_argument('--seed', type=int, default=0, help='expert and novice seed')
    parser.add_argument('--out', default='guidance_field.png', help='PNG file to write')
    args = parser.parse_args(argv)
    from guidance.novice_trial import run_trial
    from haptic_teleop.hands import NoviceHand
    from haptic_teleop.handwriting import expert_trajectory

    try:
        target = expert_trajectory(args.text, args.seed)
    except ValueError as error:
        print(f'error: {error}', file=sys.stderr)
        return 2
    felt = run_trial(NoviceHand(args.text, args.seed), target).trajectory
    out = plot_guidance(target, args.out, felt,
                        title=f'Guidance centre for {args.text!r} (arrows: 40 ms of motion)')
    print(out)
    return 0


if __name__ == '__main__':
    sys.exit(main())
