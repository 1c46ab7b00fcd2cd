"""Model store: one directory per skill and learner, replaced atomically.

Layout: ``<root>/<skill>/<learner>[_notime]/`` holding the model files and metadata.json.
A model is written into a fresh temporary directory next to its final place; only when
everything is written is it swapped in with two renames (old -> backup, new -> final), so a
reader never sees a half-written model and a failed save leaves the previous one intact.
"""

from __future__ import annotations

from collections.abc import Sequence
import json
import os
from pathlib import Path
import re
import shutil
import tempfile

from skill_learner.base import METADATA, SkillEstimator
from skill_learner.nn import NNSkill
from skill_learner.svr import SVRSkill

LEARNERS: dict[str, type[SkillEstimator]] = {'nn': NNSkill, 'svr': SVRSkill}
_NAME = re.compile(r'^[A-Za-z0-9_.-]+$')


def model_dir(root: str | os.PathLike, skill: str, learner: str, use_time: bool) -> Path:
    """Where the model of ``skill`` by ``learner`` (with or without time input) lives."""
    if not _NAME.match(skill) or skill in ('.', '..'):
        raise ValueError(f'skill name {skill!r} must be letters, digits, "_", "-" or "."')
    if learner not in LEARNERS:
        raise ValueError(f'unknown learner {learner!r}; use one of {sorted(LEARNERS)}')
    return Path(root) / skill / (learner if use_time else f'{learner}_notime')


def save_model(model: SkillEstimator, root: str | os.PathLike, skill: str) -> tuple[Path, dict]:
    """Atomically write a fitted model to its store directory; return (path, metadata)."""
    final = model_dir(root, skill, model.learner, model.use_time)
    final.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(dir=final.parent, prefix=f'.{final.name}.new-'))
    backup = final.parent / f'.{final.name}.old-{os.getpid()}'
    try:
        meta = model.save(tmp)
        meta['skill'] = skill
        _write_json(tmp / METADATA, meta)
        had_old = final.exists()
        if had_old:
            os.rename(final, backup)
        try:
            os.rename(tmp, final)
        except OSError:
            if had_old:
                os.rename(backup, final)
            raise
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    shutil.rmtree(backup, ignore_errors=True)
    return final, meta


def train_and_store(
    model: SkillEstimator, demos: Sequence[object], root: str | os.PathLike, skill: str,
) -> tuple[Path, dict]:
    """Fit ``model`` on ``demos`` and store it; nothing is written if the fit fails."""
    model_dir(root, skill, model.learner, model.use_time)
    model.fit(demos)
    return save_model(model, root, skill)


def _write_json(path: Path, data: dict) -> None:
    tmp = path.with_name(f'.{path.name}.tmp')
    tmp.write_text(json.dumps(data, indent=1))
    os.replace(tmp, path)


def read_metadata(directory: str | os.PathLike) -> dict:
    """Read the metadata.json of a stored model."""
    path = Path(directory) / METADATA
    if not path.is_file():
        raise FileNotFoundError(f'no model at {directory} (missing {METADATA})')
    return json.loads(path.read_text())


def load_model(directory: str | os.PathLike) -> SkillEstimator:
    """Load a stored model of any learner (dispatch on its metadata)."""
    learner = read_metadata(directory).get('learner')
    if learner not in LEARNERS:
        raise ValueError(f'{directory} holds an unknown learner {learner!r}')
    return LEARNERS[learner].load(directory)
