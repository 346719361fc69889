"""Lint and static types are tests too."""

from pathlib import Path
import shutil
import subprocess
import sys

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _tool(name: str) -> list[str]:
    exe = Path(sys.executable).parent / name
    if exe.exists():
        return [str(exe)]
    found = shutil.which(name)
    if found is None:
        pytest.skip(f'{name} is not installed')
    return [found]


def test_ruff():
    result = subprocess.run([*_tool('ruff'), 'check', 'contact_state_estimator', 'test', 'setup.py', 'docs', 'benchmarks', 'scripts', 'launch'],
                            cwd=ROOT, capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


@pytest.mark.heavy(14)
def test_mypy_strict():
    result = subprocess.run([*_tool('mypy'), 'contact_state_estimator', 'scripts'], cwd=ROOT,
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr
