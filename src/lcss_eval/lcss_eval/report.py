"""Report of the experiment: Tables I-III beside the paper's numbers, JSON, figures.

``report`` (the content of out/report.json) has ``letters``: for each letter ``expert``
(``demos``, ``raw_bytes``, ``duration_s``) and ``learners``: for ``nn`` and ``svr`` the
robot's scores (``lcss_5``, ``lcss_2_5``, ``dtw``, ``frechet``, ``endpoint_error_m``), its
``duration_s``, ``train_s``, ``model_bytes``, ``novice_unguided`` and ``novice_guided``
(score dicts, the novice guided by that learner's skill) and ``no_time`` (the same learner
trained without the time input: its scores, ``duration_s`` and ``stopped``). A letter's
``novice_training`` (learning over trials) holds the guiding ``skill``, the ``learning_rate``
and ``trials``: per trial the score dicts ``guided`` and ``unguided_after``. A failed run's
report also has ``failed`` (the failed stage and why) and holds only what the run finished.
Trajectories are in out/trajectories/<letter>_<role>.npz (t, xyz; see
:mod:`lcss_eval.trajectory_io`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from lcss_eval.trajectory_io import load_as_scored, write_json, write_text

#: Paper numbers (Tables I-III); None = the paper's SVR failed on 'ML'.
PAPER: dict[str, dict[str, dict[str, float | None]]] = {
    'model_kb': {'nn': {'3': 2, 'b': 4, 'ML': 6}, 'svr': {'3': 17, 'b': 14, 'ML': 21},
                 'raw': {'3': 27, 'b': 22, 'ML': 36}},
    'train_s': {'nn': {'3': 57, 'b': 62, 'ML': 183}, 'svr': {'3': 1.39, 'b': 5.62, 'ML': 9.31}},
    'lcss_pct': {'nn': {'3': 65.7, 'b': 83.5, 'ML': 42.9},
                 'svr': {'3': 87.7, 'b': 85.6, 'ML': None}},
}
LEARNERS = ('nn', 'svr')
LABELS = {'nn': 'NN', 'svr': 'SVR'}
#: Bytes per kB in the tables, as file managers count them (the paper does not say which).
KB = 1024


def _fmt(value: float | None, spec: str, missing: str = 'n/a') -> str:
    return missing if value is None else format(value, spec)


def _paper(key: str, learner: str, letter: str) -> str:
    """Format the paper's number ('failed' where the paper reports a failure)."""
    return _fmt(PAPER[key][learner].get(letter), 'g', 'failed')


def _row(cells: list[str]) -> str:
    return '| ' + ' | '.join(cells) + ' |'


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    return [_row(header), _row(['---'] * len(header)), *(_row(r) for r in rows)]


def _entry(report: dict, letter: str, learner: str) -> dict | None:
    return report['letters'][letter].get('learners', {}).get(learner)


def _entries(report: dict, needs: str | None = None):
    """(letter, learner, entry) of every learner result (that has key ``needs``)."""
    for letter in report['letters']:
        for learner in LEARNERS:
            entry = _entry(report, letter, learner)
            if entry is not None and (needs is None or entry.get(needs) is not None):
                yield letter, learner, entry


def tables_markdown(report: dict[str, Any]) -> str:
    """Tables I-III (ours beside the paper's) plus the distance, novice and no-time tables."""
    letters = list(report['letters'])
    lines = [f'### Table I: model size (kB = {KB} bytes)', '']
    rows = []
    for letter in letters:
        cells = [letter]
        for learner in LEARNERS:
            entry = _entry(report, letter, learner)
            ours = None if entry is None else entry['model_bytes'] / KB
            cells += [_fmt(ours, '.1f'), _paper('model_kb', learner, letter)]
        raw = report['letters'][letter]['expert']['raw_bytes'] / KB
        cells += [f'{raw:.1f}', _paper('model_kb', 'raw', letter)]
        rows.append(cells)
    lines += _table(['letter', 'NN ours', 'NN paper', 'SVR ours', 'SVR paper',
                     'raw data ours', 'raw data paper'], rows)
    lines += ['', '### Table II: training time (s)', '']
    rows = []
    for letter in letters:
        cells = [letter]
        for learner in LEARNERS:
            entry = _entry(report, letter, learner)
            cells += [_fmt(None if entry is None else entry['train_s'], '.2f'),
                      _paper('train_s', learner, letter)]
        rows.append(cells)
    lines += _table(['letter', 'NN ours', 'NN paper', 'SVR ours', 'SVR paper'], rows)
    lines += ['', '### Table III: LCSS of the robot against the expert (%)', '',
              "Ours with the default protocol: thresholds 5 % (2.5 %) of the expert's range "
              'per axis (floor 1 mm), window 5 % (2.5 %) of the length.', '']
    rows = []
    for letter in letters:
        cells = [letter]
        for learner in LEARNERS:
            entry = _entry(report, letter, learner)
            five = None if entry is None else 100 * entry['lcss_5']
            half = None if entry is None else 100 * entry['lcss_2_5']
            cells += [_fmt(five, '.1f'), _fmt(half, '.1f'),
                      _paper('lcss_pct', learner, letter)]
        rows.append(cells)
    lines += _table(['letter', 'NN 5 %', 'NN 2.5 %', 'NN paper', 'SVR 5 %', 'SVR 2.5 %',
                     'SVR paper'], rows)
    lines += ['', '### Distances of the robot to the expert (mm)', '']
    rows = [[letter, LABELS[learner], f'{1e3 * entry["dtw"]:.2f}',
             f'{1e3 * entry["frechet"]:.2f}', f'{1e3 * entry["endpoint_error_m"]:.2f}',
             f'{entry["duration_s"]:.2f}'] for letter, learner, entry in _entries(report)]
    lines += _table(['letter', 'learner', 'DTW / sample', 'Frechet', 'end point',
                     'duration (s)'], rows)
    lines += ['', '### Novice: LCSS 5 % against the expert (%), unguided and guided', '']
    rows = []
    for letter, learner, entry in _entries(report, 'novice_guided'):
        un, gu = entry['novice_unguided'], entry['novice_guided']
        rows.append([letter, LABELS[learner], f'{100 * un["lcss_5"]:.1f}',
                     f'{100 * gu["lcss_5"]:.1f}', f'{100 * (gu["lcss_5"] - un["lcss_5"]):+.1f}'])
    lines += _table(['letter', 'guiding skill', 'unguided', 'guided', 'gain'], rows)
    lines += _training_table(report)
    lines += ['', '### Without the time input (ablation)', '']
    rows = []
    for letter, learner, entry in _entries(report, 'no_time'):
        nt = entry['no_time']
        rows.append([letter, LABELS[learner], f'{100 * nt["lcss_5"]:.1f}',
                     f'{nt["duration_s"]:.2f}',
                     f'{report["letters"][letter]["expert"]["duration_s"]:.2f}',
                     'yes' if nt['stopped'] else 'no (stopped by the runner)'])
    lines += _table(['letter', 'learner', 'LCSS 5 %', 'duration (s)', 'expert (s)',
                     'stopped by itself'], rows)
    return '\n'.join(lines) + '\n'


def _training_curves(report: dict) -> dict[str, tuple[dict, float, list[float], list[float]]]:
    """Per letter with a training session: (session, unguided before, guided, after) in %."""
    curves = {}
    for letter, data in report['letters'].items():
        session = data.get('novice_training')
        if not session or not session['trials']:
            continue
        before = (_entry(report, letter, session['skill']) or {}).get('novice_unguided')
        if before:
            curves[letter] = (session, 100 * before['lcss_5'],
                              [100 * trial['guided']['lcss_5'] for trial in session['trials']],
                              [100 * trial['unguided_after']['lcss_5']
                               for trial in session['trials']])
    return curves


def _training_table(report: dict) -> list[str]:
    """Table of the learning over trials: LCSS 5 % of each guided trial, the unguided after."""
    curves = _training_curves(report)
    if not curves:
        return []
    trials = max(len(guided) for _, _, guided, _ in curves.values())
    rows = []
    for letter, (session, before, guided, after) in curves.items():
        cells = [f'{g:.1f} / {a:.1f}' for g, a in zip(guided, after)]
        rows.append([letter, LABELS[session['skill']], f'{session["learning_rate"]:g}',
                     f'{before:.1f}', *cells, *[''] * (trials - len(cells)),
                     f'{after[-1] - before:+.1f}'])
    header = ['letter', 'guiding skill', 'learning rate', 'unguided before',
              *[f'trial {k}: guided / unguided after' for k in range(1, trials + 1)],
              'unguided gain']
    return ['', '### Novice learning over trials: LCSS 5 % against the expert (%)', '',
            *_table(header, rows)]


def _trajectory(traj_dir: Path, letter: str, role: str) -> np.ndarray | None:
    path = traj_dir / f'{letter}_{role}.npz'
    return load_as_scored(path)[1] if path.exists() else None


def _save(fig, path: Path) -> Path:
    """Save a figure as PNG atomically and close it."""
    import matplotlib.pyplot as plt

    fig.tight_layout()
    tmp = path.with_name(f'.{path.name}.tmp.png')
    fig.savefig(tmp, dpi=110)
    plt.close(fig)
    tmp.replace(path)
    return path


def plot_letters(report: dict, traj_dir: Path, fig_dir: Path) -> list[Path]:
    """Original vs NN vs SVR per letter (like the paper's Figs. 6-9): xy and z over samples."""
    import matplotlib.pyplot as plt

    written = []
    for letter in report['letters']:
        expert = _trajectory(traj_dir, letter, 'expert')
        if expert is None:
            continue
        fig, (ax_xy, ax_z) = plt.subplots(1, 2, figsize=(10, 4.2))
        curves = [('expert (original)', expert, 'k', 2.5)]
        for learner, colour in zip(LEARNERS, ('tab:blue', 'tab:red')):
            robot = _trajectory(traj_dir, letter, f'robot_{learner}')
            if robot is not None:
                curves.append((f'robot, {LABELS[learner]}', robot, colour, 1.2))
        for label, xyz, colour, width in curves:
            # the letter is written in the x-y plane with "up" = +y (device and arm alike)
            ax_xy.plot(xyz[:, 0] * 1e3, xyz[:, 1] * 1e3, color=colour, lw=width, label=label)
            ax_z.plot(xyz[:, 2] * 1e3, color=colour, lw=width, label=label)
        ax_xy.set(title=f"'{letter}': path on the paper", xlabel='x (mm)', ylabel='y (mm)')
        ax_xy.set_aspect('equal', adjustable='datalim')
        ax_z.set(title='pen height', xlabel='sample (100 Hz)', ylabel='z (mm)')
        ax_xy.legend(fontsize=8)
        written.append(_save(fig, fig_dir / f'letter_{letter}.png'))
    return written


def plot_novice(report: dict, traj_dir: Path, fig_dir: Path) -> list[Path]:
    """Expert, unguided and guided novice per letter (the guidance experiment)."""
    import matplotlib.pyplot as plt

    written = []
    for letter in report['letters']:
        expert = _trajectory(traj_dir, letter, 'expert')
        unguided = _trajectory(traj_dir, letter, 'novice_unguided')
        if expert is None or unguided is None:
            continue
        fig, ax = plt.subplots(figsize=(5, 4.5))
        ax.plot(expert[:, 0] * 1e3, expert[:, 1] * 1e3, 'k', lw=2.5, label='expert')
        ax.plot(unguided[:, 0] * 1e3, unguided[:, 1] * 1e3, color='tab:orange',
                label='novice unguided')
        for learner, colour in zip(LEARNERS, ('tab:blue', 'tab:red')):
            guided = _trajectory(traj_dir, letter, f'novice_guided_{learner}')
            if guided is not None:
                ax.plot(guided[:, 0] * 1e3, guided[:, 1] * 1e3, color=colour,
                        label=f'novice guided by {LABELS[learner]}')
        ax.set(title=f"'{letter}': novice", xlabel='x (mm)', ylabel='y (mm)')
        ax.set_aspect('equal', adjustable='datalim')
        ax.legend(fontsize=8)
        written.append(_save(fig, fig_dir / f'novice_{letter}.png'))
    return written


def plot_guidance(report: dict, traj_dir: Path, fig_dir: Path) -> list[Path]:
    """Guidance centre and the guided novice per letter and learner (the paper's Fig. 10).

    Drawn with :func:`guidance.visualize.plot_guidance` in the device frame, from
    trajectories/<letter>_novice_guided_<learner>_target.npz and <letter>_novice_guided_<learner>.
    """
    from guidance.visualize import plot_guidance as draw
    from haptic_teleop.handwriting import PEN_DOWN_Z
    from haptic_teleop.trajectory import Trajectory
    from haptic_teleop.workspace import default_map

    wmap = default_map()

    def device(name: str) -> Trajectory | None:
        path = traj_dir / f'{name}.npz'
        if not path.exists():
            return None
        t, xyz = load_as_scored(path)
        keep = np.concatenate([[True], np.diff(t) > 0])
        pos = wmap.to_device(xyz[keep])
        return Trajectory(t[keep], pos, pen=pos[:, 2] <= PEN_DOWN_Z)

    written = []
    for letter in report['letters']:
        for learner in LEARNERS:
            target = device(f'{letter}_novice_guided_{learner}_target')
            if target is None or len(target) < 2:
                continue
            path = fig_dir / f'guidance_{letter}_{learner}.png'
            draw(target, path, felt=device(f'{letter}_novice_guided_{learner}'),
                 title=f"'{letter}': guidance centre of the {LABELS[learner]} skill")
            written.append(path)
    return written


def plot_training(report: dict, fig_dir: Path) -> list[Path]:
    """LCSS of the novice over the training trials, guided and unguided, per letter."""
    import matplotlib.pyplot as plt

    curves = _training_curves(report)
    if not curves:
        return []
    fig, ax = plt.subplots(figsize=(7, 4))
    for letter, (session, before, guided, after) in curves.items():
        trials = np.arange(1, len(guided) + 1)
        line, = ax.plot(np.concatenate([[0], trials]), [before, *after], 'o-',
                        label=f"'{letter}' unguided")
        ax.plot(trials, guided, 's--', color=line.get_color(),
                label=f"'{letter}' guided by {LABELS[session['skill']]}")
    ax.axhline(90.0, color='grey', lw=0.8, ls=':')
    ax.set(title='Novice learning over trials', xlabel='trial (0: before training)',
           ylabel='LCSS 5 % (%)')
    ax.set_xticks(np.arange(0, max(len(c[2]) for c in curves.values()) + 1))
    ax.legend(fontsize=8)
    return [_save(fig, fig_dir / 'novice_training.png')]


def plot_bars(report: dict, fig_dir: Path) -> list[Path]:
    """Bar charts of Tables I and II, ours beside the paper's (like Figs. 11-12)."""
    import matplotlib.pyplot as plt

    letters = list(report['letters'])
    written = []
    for key, title, unit, name, scale in (
            ('model_bytes', 'Table I: model size', 'kB', 'table1_model_size.png', 1.0 / KB),
            ('train_s', 'Table II: training time', 's', 'table2_training_time.png', 1.0)):
        paper_key = 'model_kb' if key == 'model_bytes' else 'train_s'
        fig, ax = plt.subplots(figsize=(7, 4))
        x = np.arange(len(letters))
        for k, learner in enumerate(LEARNERS):
            ours = [(_entry(report, letter, learner) or {}).get(key, np.nan) * scale
                    for letter in letters]
            paper = [PAPER[paper_key][learner].get(letter) or np.nan for letter in letters]
            ax.bar(x + (2 * k - 1.5) * 0.2, ours, 0.2, label=f'{LABELS[learner]} ours')
            ax.bar(x + (2 * k - 0.5) * 0.2, paper, 0.2, label=f'{LABELS[learner]} paper',
                   alpha=0.5)
        ax.set_xticks(x, [f"'{letter}'" for letter in letters])
        ax.set(title=title, ylabel=unit)
        if key == 'train_s':
            ax.set_yscale('log')
        ax.legend(fontsize=8)
        written.append(_save(fig, fig_dir / name))
    return written


def write_report(report: dict[str, Any], out: Path) -> list[Path]:
    """Write out/report.json, out/report.md and the figures in out/figures; return paths."""
    import matplotlib

    matplotlib.use('Agg')
    out = Path(out)
    traj_dir, fig_dir = out / 'trajectories', out / 'figures'
    fig_dir.mkdir(parents=True, exist_ok=True)
    figures = (plot_letters(report, traj_dir, fig_dir) + plot_novice(report, traj_dir, fig_dir)
               + plot_guidance(report, traj_dir, fig_dir) + plot_training(report, fig_dir)
               + plot_bars(report, fig_dir))
    write_json(out / 'report.json', report)
    body = ['# Skill-transfer experiment report', '',
            'Generated by `skill_experiment`; every score can be recomputed from '
            '`trajectories/*.npz` with `lcss_score --expert E.npz --candidate C.npz`.', '']
    if report.get('failed'):
        body += [f'**Incomplete: the run failed** ({report["failed"]}); this report holds '
                 'only what it finished.', '']
    body += [tables_markdown(report), '## Figures', '']
    body += [f'![{p.stem}](figures/{p.name})' for p in figures]
    notes = report.get('notes', [])
    if notes:
        body += ['', '## Notes', '', *(f'- {note}' for note in notes)]
    write_text(out / 'report.md', '\n'.join(body) + '\n')
    return [out / 'report.json', out / 'report.md', *figures]
