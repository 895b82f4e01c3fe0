"""What format 1.8's temporal post-filter gives and costs at one fixed step per animation: the
encoder with the filter (the default) and without (temporal_filter=False), in one process
(compare the ratios: the machines here are shared). The frame sections are the same either
way (the filter is out of the loop), so bpvf differs only by the FILTER sections, and the
errors by what the filter takes out. Decoding: the best of 3 (seconds per frame).

    python3 bench/filter_timing.py [--data ../shared/data] [--animations pjump,samba] [--step 0.04]
"""
import argparse
import pathlib
import time

import numpy as np

import sac

NAMES = "horse_collapse,pdance,pjump,chickencrossing,samba"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--data", default=str(pathlib.Path(__file__).resolve().parents[2] / "shared" / "data"))
    ap.add_argument("--animations", default=NAMES)
    ap.add_argument("--step", type=float, default=0.04, help="grid step, in mean edge lengths")
    a = ap.parse_args()
    for name in a.animations.split(","):
        d = np.load(pathlib.Path(a.data) / (name + ".npz"))
        F, X = d["faces"], d["frames"]
        t, n, _ = X.shape
        rows = []
        for tf in (False, True):
            r = sac.encode_with_details(F, X, step=a.step, reorder=True, temporal_filter=tf, backend="cpu")
            rec = r.reconstruction[:, r.stats["vertex_map"]]  # the input's order
            best = np.inf
            for _ in range(3):
                t0 = time.perf_counter()
                _, dec = sac.decode(r.data, backend="cpu")
                best = min(best, time.perf_counter() - t0)
            assert np.array_equal(dec, r.reconstruction)
            rows.append((8 * len(r.data) / (n * t), sac.kg_error(X, rec), sac.sted(F, X, rec), best / t))
            print("%-16s filter %-5s bpvf %.4f  KG %.4f  STED %.5f  decode %.1f ms/frame"
                  % (name, tf, rows[-1][0], rows[-1][1], rows[-1][2], 1e3 * rows[-1][3]), flush=True)
        print("%-16s with/without: bpvf %.4f  KG %.3f  STED %.3f  decode time %.2f"
              % (name, rows[1][0] / rows[0][0], rows[1][1] / rows[0][1], rows[1][2] / rows[0][2], rows[1][3] / rows[0][3]),
              flush=True)


if __name__ == "__main__":
    main()
