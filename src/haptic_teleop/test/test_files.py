"""Atomic writes leave either the old or the new file, never a partial one."""

from pathlib import Path

import pytest

from haptic_teleop.files import write_atomically, write_text_atomically


def test_replaces_content_with_readable_mode(tmp_path: Path) -> None:
    target = write_text_atomically(tmp_path / 'a' / 'x.json', '{"v": 1}')
    write_text_atomically(target, '{"v": 2}')
    assert target.read_text() == '{"v": 2}'
    assert target.stat().st_mode & 0o777 == 0o644
    assert [p.name for p in target.parent.iterdir()] == ['x.json']


def test_failed_write_keeps_the_old_file(tmp_path: Path) -> None:
    target = write_text_atomically(tmp_path / 'x.json', 'good')

    def half_then_fail(stream) -> None:
        stream.write(b'partial')
        raise OSError('disk full')

    with pytest.raises(OSError, match='disk full'):
        write_atomically(target, half_then_fail)
    assert target.read_text() == 'good'
    assert [p.name for p in tmp_path.iterdir()] == ['x.json']
