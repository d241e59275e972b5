"""The compiled grid transforms (mobika_server/grid_transforms.py) beside scipy.ndimage's, in the same process:
- the distance transform where the daemon takes it before serving (the care home's map as the inflation, the
  likelihood field and the simulator's ray caster see it; the collision model's, with the nearest cells), and on a
  1000 x 1000 grid of random walls, unsampled and anisotropic;
- the connected-component labels (8-connected as the approach and the evaluations take them, 4 as the map generator);
- the row dilation of the approach's clearance check;
- and the import each needs, in a fresh interpreter as a daemon start meets it (numpy loaded, launch.py's deferrals
  on): scipy.ndimage's beside the module's.
Each line gives both medians, their ratio and whether the answers are identical.

Usage: .venv/bin/python bench/grid_transforms_bench.py [--repeats 30]
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from scipy import ndimage

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
from mobika_server import grid_transforms  # noqa: E402
from mobika_server.mapping.grid import OCCUPIED  # noqa: E402
from mobika_server.mapping.map_io import load_map  # noqa: E402

IMPORT = ("import time, numpy, mobika_server.deferred as d; d.defer_unused_at_start(); t = time.perf_counter(); "
          "import {}; print(time.perf_counter() - t)")  # numpy loaded and the deferrals on, as in a daemon start


def median_ms(fn: Callable[[], object], repeats: int) -> float:
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return 1000.0 * statistics.median(times)


def same(a: object, b: object) -> bool:
    if isinstance(a, tuple):
        return all(same(x, y) for x, y in zip(a, b, strict=True))
    return bool(np.array_equal(np.asarray(a), np.asarray(b)))


def line(name: str, ours: Callable[[], object], theirs: Callable[[], object], repeats: int) -> None:
    t_ours, t_theirs = median_ms(ours, repeats), median_ms(theirs, repeats)
    print(f"{name:58} ours {t_ours:8.3f} ms  scipy {t_theirs:8.3f} ms  ({t_theirs / t_ours:5.2f}x)  "
          f"same: {same(ours(), theirs())}")


def import_seconds(module: str, repeats: int) -> float:
    runs = [float(subprocess.run([sys.executable, "-c", IMPORT.format(module)], capture_output=True, text=True,
                                 check=True, cwd=ROOT).stdout) for _ in range(repeats)]
    return statistics.median(runs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=30)
    ap.add_argument("--imports", type=int, default=5, help="fresh interpreters per import measured")
    args = ap.parse_args()
    if grid_transforms.compiled is None:
        raise SystemExit("the _grid_transforms extension is not built: python setup.py build_ext --inplace")
    gt, n = grid_transforms, args.repeats
    home = np.asarray(load_map(ROOT / "config" / "worlds" / "care_home.yaml").data) >= OCCUPIED
    rng = np.random.default_rng(1)
    walls = rng.random((1000, 1000)) < 0.002
    walls[::97, :] = walls[:, ::89] = True
    print(f"care home map {home.shape[0]} x {home.shape[1]}, {int(home.sum())} occupied cells")
    line("distances, care home", lambda: gt.distance_transform_edt(~home),
         lambda: ndimage.distance_transform_edt(~home), n)
    line("distances + nearest cells, care home (collision model)",
         lambda: gt.distance_transform_edt(~home, return_indices=True),
         lambda: ndimage.distance_transform_edt(~home, return_indices=True), n)
    line("distances, 1000 x 1000 walls", lambda: gt.distance_transform_edt(~walls),
         lambda: ndimage.distance_transform_edt(~walls), max(n // 5, 1))
    line("distances, 1000 x 1000 walls, sampling (0.05, 0.03)",
         lambda: gt.distance_transform_edt(~walls, (0.05, 0.03)),
         lambda: ndimage.distance_transform_edt(~walls, (0.05, 0.03)), max(n // 5, 1))
    eight = np.ones((3, 3), dtype=bool)
    line("labels 8-connected, care home free cells", lambda: gt.label(~home, diagonal=True),
         lambda: ndimage.label(~home, structure=eight), n)
    line("labels 4-connected, care home free cells", lambda: gt.label(~home), lambda: ndimage.label(~home), n)
    window = np.pad(home[60:140, 100:220].astype(np.uint8), ((9, 9), (0, 0)))
    line("row dilation by 9 cells, an approach window 98 x 120", lambda: gt.dilate_rows(window, 9),
         lambda: ndimage.maximum_filter1d(window, 9, axis=1, mode="constant", cval=0).astype(bool), n)
    ours, theirs = import_seconds("mobika_server.grid_transforms", args.imports), import_seconds(
        "scipy.ndimage", args.imports)
    print(f"{'import, fresh interpreter (numpy loaded, deferrals on)':58} ours {1000 * ours:8.3f} ms  scipy {1000 * theirs:8.3f} ms"
          f"  ({theirs / ours:5.2f}x)")


if __name__ == "__main__":
    main()
