"""Shared fixtures: simulated recordings with ground truth, and the shared real data."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

#: The real recordings of ../shared/data (see its README); absent in a user's clone.
SHARED_DATA = Path(__file__).resolve().parents[1].parent / "shared" / "data"


@pytest.fixture(scope="session")
def shared_data() -> Path:
    if not SHARED_DATA.is_dir():
        pytest.skip(f"the shared real data are not here ({SHARED_DATA}); they are in CI")
    return SHARED_DATA


#: The environment the suite started in (before any test could change it).
_ENVIRONMENT = dict(os.environ)


@pytest.fixture(autouse=True)
def _environment_as_started():
    """Give every test the environment the suite started in.

    Dask's nanny sets OMP_NUM_THREADS=1 (and OpenBLAS', MKL's) in the parent process
    when it spawns workers, also from module-scoped fixtures; a command run by a later
    test would inherit one BLAS thread and round differently from the test process
    (6e-4 relative on the robust path's reprojection error, whose rejections are
    decided on rounded residuals).
    """
    os.environ.clear()
    os.environ.update(_ENVIRONMENT)
    yield
