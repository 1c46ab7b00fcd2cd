"""Paths from parameters and services stay inside their data root."""

from pathlib import Path

import pytest

from haptic_teleop.paths import resolve_inside


def test_relative_and_absolute_paths_inside_the_root(tmp_path: Path) -> None:
    assert resolve_inside('bags/a', tmp_path) == tmp_path.resolve() / 'bags' / 'a'
    assert resolve_inside(tmp_path / 'x', tmp_path) == tmp_path.resolve() / 'x'


@pytest.mark.parametrize('escape', ['../etc/passwd', '/etc/passwd', 'a/../../b'])
def test_escapes_are_refused(tmp_path: Path, escape: str) -> None:
    with pytest.raises(ValueError, match='outside the data root'):
        resolve_inside(escape, tmp_path / 'root')


def test_symlink_out_of_the_root_is_refused(tmp_path: Path) -> None:
    root = tmp_path / 'root'
    root.mkdir()
    (root / 'link').symlink_to(tmp_path)
    with pytest.raises(ValueError, match='outside the data root'):
        resolve_inside('link/secret', root)
