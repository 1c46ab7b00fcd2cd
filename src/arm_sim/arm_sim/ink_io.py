"""Saving the ink trace: paths confined to a data root, atomic .npy writes (no rclpy)."""

from __future__ import annotations

import os
from pathlib import Path
import tempfile

import numpy as np


def resolve_under(root: str | Path, path: str | Path) -> Path:
    """Resolve ``path`` (relative to ``root`` unless absolute) and require it inside ``root``.

    Raises ValueError for paths that escape the root (``..``, symlinks, other absolute
    paths) or that do not end in ``.npy``.
    """
    base = Path(root).expanduser().resolve()
    target = (base / Path(path).expanduser()).resolve()
    if not target.is_relative_to(base):
        raise ValueError(f'{path} is outside the data root {base}')
    if target.suffix != '.npy':
        raise ValueError(f'{path}: ink files end in .npy')
    return target


def save_npy_atomic(path: Path, array: np.ndarray) -> None:
    """Write ``array`` to ``path`` via a temporary file in the same directory + os.replace."""
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f'.{path.name}.', suffix='.tmp')
    try:
        with os.fdopen(handle, 'wb') as stream:
            np.save(stream, np.asarray(array), allow_pickle=False)
            stream.flush()
            os.fsync(stream.fileno())
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
