"""Confinement of file paths that arrive through parameters and services."""

from __future__ import annotations

import os
from pathlib import Path


def resolve_inside(path: str | os.PathLike, root: str | os.PathLike) -> Path:
    """Resolve ``path`` (relative paths are taken from ``root``) and require it inside ``root``.

    Symbolic links and ``..`` are resolved first, so neither can escape the root. Raises
    ``ValueError`` with a clear message otherwise.
    """
    root_path = Path(root).expanduser().resolve()
    candidate = Path(path).expanduser()
    if not candidate.is_absolute():
        candidate = root_path / candidate
    resolved = candidate.resolve()
    if resolved != root_path and root_path not in resolved.parents:
        raise ValueError(f'path {str(path)!r} is outside the data root {str(root_path)!r}')
    return resolved
