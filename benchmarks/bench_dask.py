"""The Dask backend: memory and throughput beyond memory, and against numpy in memory.

Run:  python benchmarks/bench_dask.py [--write BENCHMARKS.md] [--quick]

1. The factorization route on Dask: the 2F x 2F Gram matrix accumulated over blocks
   (what mvfactor.chunked does) against ``dask.array.linalg.tsqr`` of the tall-skinny
   W^T, same blocks, time and agreement.
2. Dask against numpy in memory (8 views, 25 points), interleaved medians: numpy's
   ``reconstruct(xy)`` against ``reconstruct(dask array).points3d.compute()`` on the
   threaded scheduler, blocks of 10,000 frames. Target: within 2x.
3. Throughput and peak memory against the number of frames up to 10^6 (8 views, 25
   points), each size in a fresh process: tracks made block by block by a synthetic
   rank-3 + noise generator (never whole in memory), points written to a zarr store.
4. A zarr store of 1.2 GiB (8 views, 400,000 frames, 25 points, float64), written block
   by block, reconstructed and written back to zarr: in one process (threaded
   scheduler) and by the CLI on a local cluster of 2 worker processes. Target: peak
   memory under 600 MiB.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import interleaved_medians, machine_description, replace_section  # noqa: E402

N_VIEWS, N_POINTS = 8, 25
BLOCK = 10_000


def synthetic_block(n_views: int, t0: int, n_frames: int, n_points: int) -> np.ndarray:
    """Frames t0 .. t0 + n_frames - 1 of a deforming cloud in orthographic views, 0.5 px."""
    from scipy.spatial.transform import Rotation

    shape = np.random.default_rng(0).normal(scale=0.3, size=(n_points, 3))
    phase = np.random.default_rng(1).uniform(0, 2 * np.pi, size=(n_points, 3))
    rotations = Rotation.random(n_views, random_state=0).as_matrix()
    t = (t0 + np.arange(n_frames))[:, None, None] / 10.0
    points = shape + 0.1 * np.sin(t + phase)
    xy = np.einsum("tpk,fck->ftpc", points, 200.0 * rotations[:, :2]) + 320.0
    xy += np.random.default_rng(1000 + t0).normal(scale=0.5, size=xy.shape)
    return xy


def synthetic_dask(n_frames: int, block: int = BLOCK):
    import dask.array as da

    chunks = (
        (N_VIEWS,),
        tuple(min(block, n_frames - t) for t in range(0, n_frames, block)),
        (N_POINTS,),
        (2,),
    )

    def make(block_info=None):
        (t0, t1) = block_info[None]["array-location"][1]
        return synthetic_block(N_VIEWS, t0, t1 - t0, N_POINTS)

    return da.map_blocks(make, chunks=chunks, dtype=np.float64, meta=np.empty((0, 0, 0, 0)))


def routes(n_frames: int, repeats: int) -> list[str]:
    import dask
    import dask.array as da

    from mvfactor.measurement import measurement_matrix

    xy = synthetic_block(N_VIEWS, 0, n_frames, N_POINTS)
    w = measurement_matrix(xy)  # centred
    wt = da.from_array(np.ascontiguousarray(w.T), chunks=(BLOCK * N_POINTS, -1))

    def gram():
        return np.linalg.eigvalsh((wt.T @ wt).compute())

    def tsqr():
        _, r = da.linalg.tsqr(wt)
        return np.linalg.svd(r.compute(), compute_uv=False)

    with dask.config.set(scheduler="threads"):
        t_gram, t_tsqr = interleaved_medians([gram, tsqr], repeats)
        s_gram = np.sqrt(np.sort(gram())[::-1][:3])
        s_tsqr = tsqr()[:3]
    exact = np.linalg.svd(w, compute_uv=False)[:3]
    return [
        "| route (W^T in blocks of 10,000 frames, threads) | time | top-3 singular values vs "
        "LAPACK SVD |",
        "|---|---:|---:|",
        f"| Gram W W^T summed over blocks, then eigh | {1e3 * t_gram:.0f} ms | "
        f"{np.max(np.abs(s_gram - exact) / exact):.1e} |",
        f"| dask.array.linalg.tsqr, then SVD of R | {1e3 * t_tsqr:.0f} ms | "
        f"{np.max(np.abs(s_tsqr - exact) / exact):.1e} |",
        "",
        f"At {N_VIEWS} views x {N_POINTS} points x {n_frames:,} frames: tsqr / Gram = "
        f"{t_tsqr / t_gram:.1f}. The Gram route is what the backend uses (its rank-3 part "
        "is as accurate; see also bench_core's route section).",
    ]


def side_by_side(sizes: list[int], repeats: int) -> list[str]:
    import dask
    import dask.array as da

    import mvfactor

    lines = [
        "| frames | numpy in memory | dask (threads, blocks of 10,000) | dask / numpy | "
        "max relative difference |",
        "|---:|---:|---:|---:|---:|",
    ]
    with dask.config.set(scheduler="threads"):
        for n_frames in sizes:
            xy = synthetic_block(N_VIEWS, 0, n_frames, N_POINTS)
            chunked = da.from_array(xy, chunks=(-1, BLOCK, -1, -1))

            def on_dask(chunked=chunked):
                return mvfactor.reconstruct(chunked).points3d.compute()

            t_numpy, t_dask = interleaved_medians(
                [partial(mvfactor.reconstruct, xy), on_dask], repeats
            )
            ref = mvfactor.reconstruct(xy).points3d
            diff = float(np.max(np.abs(on_dask() - ref)) / np.max(np.abs(ref)))
            lines.append(
                f"| {n_frames:,} | {1e3 * t_numpy:.0f} ms | {1e3 * t_dask:.0f} ms | "
                f"{t_dask / t_numpy:.2f} | {diff:.1e} |"
            )
    return lines


#: VmHWM of /proc/self/status: this process's peak resident memory (ru_maxrss would carry
#: the parent's over exec).
_HWM = """
def vm_hwm():
    for line in open("/proc/self/status"):
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
"""

_CHILD_SYNTHETIC = (
    _HWM
    + """
import json, resource, sys, time, dask
sys.path.insert(0, {bench!r})
from bench_dask import synthetic_dask
import mvfactor
from mvfactor.io.zarr_store import write_points3d_zarr
with dask.config.set(scheduler="threads"):
    start = time.perf_counter()
    result = mvfactor.reconstruct(synthetic_dask({n_frames}))
    write_points3d_zarr({out!r}, result.points3d, result.frames, result.points, None)
    seconds = time.perf_counter() - start
print(json.dumps({{"seconds": seconds, "peak_mib": vm_hwm()}}))
"""
)

_CHILD_ZARR = (
    _HWM
    + """
import json, resource, sys, time, dask
import mvfactor
from mvfactor.io.zarr_store import read_tracks_zarr, write_points3d_zarr
with dask.config.set(scheduler="threads"):
    start = time.perf_counter()
    result = mvfactor.reconstruct(read_tracks_zarr({store!r}))
    write_points3d_zarr({out!r}, result.points3d, result.frames, result.points, None)
    seconds = time.perf_counter() - start
print(json.dumps({{"seconds": seconds, "peak_mib": vm_hwm()}}))
"""
)

_CHILD_CLI = """
import json, resource, subprocess, sys, time
start = time.perf_counter()
done = subprocess.run([sys.executable, "-m", "mvfactor", "reconstruct", {store!r},
                       "--backend", "dask", "-o", {out!r}], capture_output=True, text=True)
seconds = time.perf_counter() - start
assert done.returncode == 0, done.stderr
print(json.dumps({{"seconds": seconds,
                  "peak_mib": resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024}}))
"""


def in_child(code: str) -> dict[str, float]:
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(done.stderr)
    return json.loads(done.stdout.strip().splitlines()[-1])


def throughput(sizes: list[int], scratch: Path) -> list[str]:
    lines = [
        "| frames | tracks (never whole in memory) | time | frames per second | peak memory "
        "(process) |",
        "|---:|---:|---:|---:|---:|",
    ]
    bench = str(Path(__file__).resolve().parent)
    for n_frames in sizes:
        out = scratch / f"points-{n_frames}.zarr"
        measured = in_child(_CHILD_SYNTHETIC.format(bench=bench, n_frames=n_frames, out=str(out)))
        shutil.rmtree(out, ignore_errors=True)
        size = N_VIEWS * n_frames * N_POINTS * 2 * 8 / 2**30
        lines.append(
            f"| {n_frames:,} | {size:.2f} GiB | {measured['seconds']:.1f} s | "
            f"{n_frames / measured['seconds']:,.0f} | {measured['peak_mib']:.0f} MiB |"
        )
    return lines


def zarr_case(n_frames: int, scratch: Path) -> list[str]:
    from mvfactor.io.zarr_store import write_tracks_zarr

    store = scratch / "tracks.zarr"
    start = time.perf_counter()
    write_tracks_zarr(
        store,
        (N_VIEWS, n_frames, N_POINTS),
        (
            (t0, synthetic_block(N_VIEWS, t0, min(BLOCK, n_frames - t0), N_POINTS))
            for t0 in range(0, n_frames, BLOCK)
        ),
        chunk_frames=BLOCK,
    )
    written = time.perf_counter() - start
    on_disk = sum(p.stat().st_size for p in store.rglob("*") if p.is_file()) / 2**30
    size = N_VIEWS * n_frames * N_POINTS * 2 * 8 / 2**30
    own = in_child(_CHILD_ZARR.format(store=str(store), out=str(scratch / "own.zarr")))
    cli = in_child(_CHILD_CLI.format(store=str(store), out=str(scratch / "cli")))
    shutil.rmtree(store, ignore_errors=True)
    return [
        f"Tracks of {size:.2f} GiB as float64 ({N_VIEWS} views x {n_frames:,} frames x "
        f"{N_POINTS} points; {on_disk:.2f} GiB on disk, zarr's default compression), written "
        f"block by block in {written:.0f} s; points3d {n_frames * N_POINTS * 24 / 2**20:.0f} "
        "MiB written back to zarr.",
        "",
        "| run | time | frames per second | peak memory |",
        "|---|---:|---:|---:|",
        f"| one process, threaded scheduler (`read_tracks_zarr`, `reconstruct`, "
        f"`write_points3d_zarr`) | {own['seconds']:.1f} s | "
        f"{n_frames / own['seconds']:,.0f} | {own['peak_mib']:.0f} MiB (the process) |",
        f"| `mvfactor reconstruct tracks.zarr --backend dask` (local cluster, 2 worker "
        f"processes; time includes starting Python and the cluster) | {cli['seconds']:.1f} s | "
        f"{n_frames / cli['seconds']:,.0f} | {cli['peak_mib']:.0f} MiB (the largest of the "
        "CLI process and its workers) |",
        "",
        f"Target: peak under 600 MiB — {'met' if own['peak_mib'] < 600 else 'missed'} in one "
        f"process ({own['peak_mib']:.0f} MiB), "
        f"{'met' if cli['peak_mib'] < 600 else 'missed'} per process on the cluster.",
    ]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--write", type=Path, help="Put the results into this markdown file.")
    parser.add_argument("--quick", action="store_true", help="Small sizes, few repeats.")
    parser.add_argument("--memory-only", action="store_true", help="Sections 3 and 4 only.")
    args = parser.parse_args()
    if args.quick:
        route_frames, fit_sizes, flow_sizes, zarr_frames, repeats = (
            20_000,
            [10_000, 20_000],
            [10_000, 30_000],
            30_000,
            2,
        )
    else:
        route_frames, fit_sizes, flow_sizes, zarr_frames, repeats = (
            200_000,
            [10_000, 100_000, 200_000],
            [10_000, 100_000, 400_000, 1_000_000],
            400_000,
            5,
        )
    scratch = Path(tempfile.mkdtemp(prefix="mvfactor-bench-dask-", dir="/tmp"))
    try:
        sections = [
            "## Dask backend: larger than memory (`benchmarks/bench_dask.py`)",
            "",
            f"Machine: {machine_description()}. Dask {_version('dask')}, distributed "
            f"{_version('distributed')}, zarr {_version('zarr')}. Peak memory: VmHWM "
            "of a fresh process per measurement (the cluster row: ru_maxrss of the "
            "largest of the CLI process and its workers).",
            "",
            *(
                []
                if args.memory_only
                else [
                    "### The route: Gram matrix against tall-skinny QR",
                    "",
                    *routes(route_frames, repeats=3),
                    "",
                    f"### Dask against numpy in memory ({N_VIEWS} views, {N_POINTS} "
                    "points, complete tracks, Algorithm S)",
                    "",
                    *side_by_side(fit_sizes, repeats),
                    "",
                    "Target: the dask path within 2x of numpy's time at sizes where both fit.",
                    "",
                ]
            ),
            f"### Throughput and peak memory against the frames ({N_VIEWS} views, "
            f"{N_POINTS} points)",
            "",
            *throughput(flow_sizes, scratch),
            "",
            "### A 1.2 GiB zarr store, Algorithm S, back to zarr",
            "",
            *zarr_case(zarr_frames, scratch),
        ]
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    text = "\n".join(sections)
    print(text)
    if args.write and not args.memory_only:
        replace_section(args.write, "bench_dask", text)


def _version(name: str) -> str:
    from importlib.metadata import version

    return version(name)


if __name__ == "__main__":
    main()
