"""What format 1.6's mixed references cost in time, and what fewer of them give back: the
encoder with each mixed_refs value (default 8 and 0, none) at one fixed step per animation,
encode once, decode the best of 3, in one process (compare the ratios: the machines here are
shared). Prints bpvf and STED too: the step is fixed, so fewer references cost bits and move
STED a little.

    python3 bench/mix_timing.py [--data ../shared/data] [--refs 8,4,2,1,0] [--animations pdance]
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
    ap.add_argument("--refs", default="8,0", help="the mixed_refs values, comma-separated")
    ap.add_argument("--animations", default=",".join(c[0] for c in CASES))
    a = ap.parse_args()
    for name, step in CASES:
        if name not in a.animations.split(","):
            continue
        d = np.load(pathlib.Path(a.data) / (name + ".npz"))
        F, X = d["faces"], d["frames"]
        for m in (int(x) for x in a.refs.split(",")):
            t = time.perf_counter()
            res = sac.encode_with_details(F, X, step=step, mixed_refs=m, backend="cpu")
            te = time.perf_counter() - t
            r = res.data
            sted = sac.sted(F, X, res.reconstruction)  # the input order is kept
            best = 1e9
            for _ in range(3):
                t = time.perf_counter()
                sac.decode(r, backend="cpu")
                best = min(best, time.perf_counter() - t)
            print("%s step %g mixed_refs %d: %.4f bpvf, STED %.4f, encode %.0f ms/frame, decode %.1f ms/frame (best of 3)"
                  % (name, step, m, len(r) * 8 / X.shape[0] / X.shape[1], sted, 1000 * te / X.shape[0],
                     1000 * best / X.shape[0]), flush=True)


if __name__ == "__main__":
    main()
