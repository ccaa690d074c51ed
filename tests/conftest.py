"""Shared fixtures: simulated recordings with ground truth, and the shared real data."""

from __future__ import annotations

import os
import re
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


#: The repository's root (the folder pytest is normally started from).
REPOSITORY = Path(__file__).resolve().parents[1]
#: What mvfactor's atomic writers leave only when interrupted or misdirected: a staged
#: output folder (``.<name>.partial-<pid>``, ``.<name>.old-<pid>``) or a zarr store
#: being written (``.<name>.zarr.<hex>.tmp``).
LEFT_BEHIND = re.compile(r"\..+\.(partial|old)-\d+|\..+\.[0-9a-f]+\.tmp")


def left_behind(folder: Path) -> set[str]:
    """The names in ``folder`` that are an atomic writer's leftovers."""
    return {p.name for p in folder.iterdir() if LEFT_BEHIND.fullmatch(p.name)}


@pytest.fixture(autouse=True)
def _nothing_left_in_the_repository():
    """Fail the test that leaves a staged folder in the repository or the working directory.

    Commands are run in a test's own ``tmp_path``; a test or a worker process writing by
    a relative path into the folder pytest was started from once left two zarr stores
    there, which were committed.
    """
    folders = {REPOSITORY, Path.cwd()}
    before = {folder: left_behind(folder) for folder in folders}
    yield
    for folder in folders:
        new = left_behind(folder) - before[folder]
        if new:
            pytest.fail(f"the test left {sorted(new)} in {folder}", pytrace=False)
