"""Load trajectories to score (bags or .npz) and write result files atomically.

The .npz format of out/trajectories/ holds two arrays: ``t`` (N,) seconds and ``xyz``
(N, 3) metres in the arm_base frame; load it with ``numpy.load(path)`` (no pickle).
"""

from __future__ import annotations

import json
import os
from pathlib import Path
import tempfile
from typing import Any

import numpy as np

from lcss_eval.metrics import as_txyz, trim_rest


def load_trajectory(path: str | os.PathLike, topic: str = '/arm/ee_pose'
                    ) -> tuple[np.ndarray, np.ndarray]:
    """``(t, xyz)`` from an .npz file (keys t, xyz) or the pose ``topic`` of a rosbag2 bag."""
    path = Path(path)
    if not path.exists():
        raise FileNotFoundError(f'no such trajectory file or bag: {path}')
    if path.suffix == '.npz':
        with np.load(path, allow_pickle=False) as data:
            if 't' not in data or 'xyz' not in data:
                raise ValueError(f'{path} needs arrays t and xyz, has {sorted(data.files)}')
            return as_txyz((data['t'], data['xyz']))
    from haptic_teleop.bag_io import read_trajectory

    traj = read_trajectory(path, pose_topic=topic, twist_topic=None)
    return as_txyz((traj.t, traj.pos))


def load_as_scored(path: str | os.PathLike, topic: str = '/arm/ee_pose'
                   ) -> tuple[np.ndarray, np.ndarray]:
    """:func:`load_trajectory` as the score sees it: the resting head and tail dropped, once."""
    return trim_rest(*load_trajectory(path, topic))


def _atomic_write(path: Path, write) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f'.{path.name}.', suffix='.tmp')
    try:
        with os.fdopen(fd, 'wb') as handle:
            write(handle)
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise


def save_npz(path: str | os.PathLike, t: np.ndarray, xyz: np.ndarray) -> None:
    """Write ``t`` and ``xyz`` to ``path`` (.npz) atomically."""
    t, xyz = as_txyz((t, xyz))
    _atomic_write(Path(path), lambda handle: np.savez(handle, t=t, xyz=xyz))


def write_text(path: str | os.PathLike, text: str) -> None:
    """Write a text file atomically."""
    _atomic_write(Path(path), lambda handle: handle.write(text.encode()))


def write_json(path: str | os.PathLike, data: Any) -> None:
    """Write pretty JSON atomically."""
    write_text(path, json.dumps(data, indent=2, sort_keys=True) + '\n')
