"""What format 1.6's mixed references cost in time: the default encoder (mixed_refs 8) against
mixed_refs 0 at one fixed step per animation, encode once, decode the best of 3, in one
process (compare the ratios: the machines here are shared).

    python3 bench/mix_timing.py [--data ../shared/data]
"""
import argparse
import pathlib
import time

import numpy as np

import sac

CASES = [("pdance", 0.035), ("samba", 0.034)]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=str(pathlib.Path(__file__).resolve().parents[2] / "shared" / "data"))
    a = ap.parse_args()
    for name, step in CASES:
        d = np.load(pathlib.Path(a.data) / (name + ".npz"))
        F, X = d["faces"], d["frames"]
        for m in (8, 0):
            t = time.perf_counter()
            r = sac.encode(F, X, step=step, mixed_refs=m, backend="cpu")
            te = time.perf_counter() - t
            best = 1e9
            for _ in range(3):
                t = time.perf_counter()
                sac.decode(r, backend="cpu")
                best = min(best, time.perf_counter() - t)
            print("%s step %g mixed_refs %d: %.4f bpvf, encode %.0f ms/frame, decode %.1f ms/frame (best of 3)"
                  % (name, step, m, len(r) * 8 / X.shape[0] / X.shape[1], 1000 * te / X.shape[0],
                     1000 * best / X.shape[0]), flush=True)


if __name__ == "__main__":
    main()
