"""The predictive mode's decoder with its temporal post-filter on every backend: the drift
between backends over a long animation (it must be 0: the filter's estimate is bit-identical on
OpenCL) and the decode time of each, in one run.

    python3 bench/filter_backends.py [--frames 1000] [--nx 40] [--ny 30] [--step 0.05] [--shared NAME]

The animation is generated (tests/python/test_backend_filter.py's travelling wave on an
nx x ny grid, with noise); --shared NAME decodes ../shared/data/NAME.npz instead. It is
encoded once on the C path; the stream is then decoded on "cpu" and on every "opencl:"
backend. Prints, per backend, the decode time (the best of --reps) and the largest
|difference| from the cpu decode over all frames and coordinates.
"""
import argparse
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "tests" / "python"))

import sac  # noqa: E402
from test_backend_filter import wave  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--frames", type=int, default=1000)
    ap.add_argument("--nx", type=int, default=40)
    ap.add_argument("--ny", type=int, default=30)
    ap.add_argument("--step", type=float, default=0.05)
    ap.add_argument("--reps", type=int, default=2)
    ap.add_argument("--shared", default=None)
    a = ap.parse_args()
    if a.shared:
        faces, frames = sac.load(ROOT.parent / "shared" / "data" / (a.shared + ".npz"))
        label = a.shared
    else:
        faces, frames = wave(a.nx, a.ny, a.frames)
        label = "wave %dx%d" % (a.nx, a.ny)
    t = time.perf_counter()
    data = sac.encode(faces, frames, step=a.step, backend="cpu")
    print("%s: %d vertices, %d frames, encoded in %.1f s (%d bytes, filter passes %d)" % (
        label, frames.shape[1], len(frames), time.perf_counter() - t, len(data), sac.info(data)["temporal_filter"]))
    ref = None
    for b in ["cpu"] + [b for b in sac.backends() if b.startswith("opencl:")]:
        best = None
        for _ in range(a.reps):
            t = time.perf_counter()
            _, out = sac.decode(data, backend=b)
            dt = time.perf_counter() - t
            best = dt if best is None else min(best, dt)
        if ref is None:
            ref = out
        diff = float(np.abs(out.astype(np.float64) - ref).max())
        print("  %-60s decode %.2f s (%.2f ms/frame), max |diff| from cpu %.3g, identical %s" % (
            b, best, 1e3 * best / len(frames), diff, np.array_equal(out, ref)))


if __name__ == "__main__":
    main()
