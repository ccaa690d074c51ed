"""The repository itself: no output of a run is committed, and .gitignore keeps it out."""

import shutil
import subprocess

import pytest

from conftest import LEFT_BEHIND, REPOSITORY, left_behind

#: Names an interrupted or misdirected atomic writer leaves (mvfactor.io.atomic).
LEFTOVERS = (".out.partial-16949/", ".points3d.zarr.6fe4fcc521ff.tmp/", ".out.old-17/")


def git(*args):
    if shutil.which("git") is None or not (REPOSITORY / ".git").exists():
        pytest.skip("not a git checkout")
    return subprocess.run(
        ["git", *args], cwd=REPOSITORY, capture_output=True, text=True, check=False
    )


def test_no_staged_output_folder_is_committed():
    tracked = git("ls-files").stdout.splitlines()
    committed = {
        part for path in tracked for part in path.split("/") if LEFT_BEHIND.fullmatch(part)
    }
    assert committed == set()


@pytest.mark.parametrize("name", LEFTOVERS)
def test_gitignore_keeps_staged_folders_out(name):
    # an independent list of the names the writers use: io/atomic.py's _STAGING and
    # _RETIRED, zarr's temporary store
    assert LEFT_BEHIND.fullmatch(name.rstrip("/"))
    probe = f"{name}points3d/c/0/0/0"
    assert git("check-ignore", "--no-index", "-q", probe).returncode == 0, probe


def test_the_guard_sees_a_leftover(tmp_path):
    (tmp_path / ".out.partial-123").mkdir()
    (tmp_path / ".points3d.zarr.e211a92f9706.tmp").mkdir()
    (tmp_path / "out").mkdir()
    (tmp_path / ".hidden").mkdir()
    assert left_behind(tmp_path) == {".out.partial-123", ".points3d.zarr.e211a92f9706.tmp"}
