"""Lint and type checks run as part of the test suite, so CI enforces them."""

import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def run_tool(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=600)


@pytest.mark.skipif(shutil.which("ruff") is None, reason="ruff is not installed")
def test_ruff_finds_nothing():
    # without the cache: a file's cached verdict can hide what moved around it (an import
    # sorted by where a module used to be)
    process = run_tool("ruff", "check", "--no-cache", "src", "tests", "benchmarks")
    assert process.returncode == 0, process.stdout + process.stderr
    process = run_tool("ruff", "format", "--no-cache", "--check", "src", "tests", "benchmarks")
    assert process.returncode == 0, process.stdout + process.stderr


@pytest.mark.skipif(importlib.util.find_spec("mypy") is None, reason="mypy is not installed")
def test_mypy_finds_nothing():
    process = run_tool(sys.executable, "-m", "mypy")
    assert process.returncode == 0, process.stdout + process.stderr


def test_import_loads_no_heavy_or_optional_library():
    code = (
        "import sys, mvfactor, mvfactor.cli; "
        "print(sorted(m for m in ('matplotlib', 'scipy.signal', 'scipy.optimize', "
        "'scipy.interpolate', 'xarray', 'ezc3d', 'h5py', 'pandas', 'dask', 'rich', 'plotly') "
        "if m in sys.modules))"
    )
    process = run_tool(sys.executable, "-c", code)
    assert process.returncode == 0, process.stderr
    assert process.stdout.strip() == "[]"
