"""Ablations of both modes, each technique on its own (bpvf for the whole stream, KG %, STED).

    python3 bench/ablations.py [--predictive-only] [NAME ...]      (default: horse_collapse)

Paper mode (l = 100, 18 bits): polar decomposition on/off (the paper's Fig 5), arithmetic
coding on/off (Fig 9), the number of bases, the quantization bits.
Predictive mode: I-frame periods (the rate cost of random access) at the default step, with
B-frames (gop 8) and without (gop 1).
Reads ../shared/data/NAME.npz.
"""
import pathlib
import sys
import time

import numpy as np

import sac

DATA = pathlib.Path(__file__).resolve().parents[1].parent / "shared" / "data"


def run(name, faces, frames, label, **opts):
    t = time.perf_counter()
    res = sac.encode_with_details(faces, frames, backend="cpu", **opts)
    dt = time.perf_counter() - t
    info = sac.info(res.data)
    print("| %s | %s | %.3f | %.3f | %.3f | %.4f | %.1f |" % (
        name, label, info["bpvf"], info["bpvf_pframes"], sac.kg_error(frames, res.reconstruction),
        sac.sted(faces, frames, res.reconstruction), dt), flush=True)


def main():
    args = sys.argv[1:]
    predictive_only = "--predictive-only" in args
    names = [a for a in args if a != "--predictive-only"] or ["horse_collapse"]
    print("| animation | variant | bpvf | bpvf P | KG % | STED | encode s |")
    print("|---|---|---|---|---|---|---|")
    for name in names:
        d = np.load(DATA / (name + ".npz"))
        faces, frames = d["faces"], d["frames"]
        if not predictive_only:
            run(name, faces, frames, "paper", mode="paper")
            run(name, faces, frames, "paper, polar off", mode="paper", polar=False)
            run(name, faces, frames, "paper, arithmetic coding off", mode="paper", entropy_coding=False)
            for l in (10, 50, 200):
                run(name, faces, frames, "paper, l = %d" % l, mode="paper", bases=l)
            for b in (12, 14, 16):
                run(name, faces, frames, "paper, %d bits" % b, mode="paper", bits=b)
        run(name, faces, frames, "predictive (default step 0.02, gop 8)")
        for k in (8, 16, 32):
            run(name, faces, frames, "predictive, I-frame every %d" % k, iframe_period=k)
        run(name, faces, frames, "predictive, gop 1 (P-frames only)", gop=1)
        for k in (10, 30):
            run(name, faces, frames, "predictive, gop 1, I-frame every %d" % k, gop=1, iframe_period=k)


if __name__ == "__main__":
    main()
