"""The hand-written stubs of the compiled module match it (mypy.stubtest)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest


def test_stubtest() -> None:
    pytest.importorskip("mypy")
    root = Path(__file__).resolve().parents[1]
    r = subprocess.run(
        [sys.executable, "-m", "mypy.stubtest", "hexrun_gym._hexrun"],
        capture_output=True,
        text=True,
        cwd=root,
    )
    assert r.returncode == 0, r.stdout + r.stderr


def test_mypy_whole_package() -> None:
    pytest.importorskip("mypy")
    # The files of pyproject.toml's [tool.mypy]: the hexrun_gym and training packages.
    root = Path(__file__).resolve().parents[1]
    r = subprocess.run(
        [sys.executable, "-m", "mypy"],
        capture_output=True,
        text=True,
        cwd=root,
    )
    assert r.returncode == 0, r.stdout + r.stderr
