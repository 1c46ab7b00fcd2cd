"""Lint with the ament conventions (pycodestyle, pyflakes, pep257 docstrings, line length 99)."""

from pathlib import Path
import subprocess
import sys

ROOT = Path(__file__).resolve().parents[1]


def test_ruff_clean() -> None:
    ruff = Path(sys.prefix) / 'bin' / 'ruff'
    result = subprocess.run(
        [str(ruff), 'check', '--no-cache', 'src', 'tests', 'scripts', 'conftest.py'],
        cwd=ROOT, capture_output=True, text=True,
    )
    assert result.returncode == 0, result.stdout + result.stderr
