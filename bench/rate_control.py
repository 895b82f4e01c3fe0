"""Rate control on the shared animations: for each, the default mode aimed at STED 0.02, at
KG 0.5 %, at both (libsac 0.6.1: the largest step meeting both) and at 2.0 bpvf, and at the
loose end, where the encoder's group size changes with the step (gop 16 from a step of 0.2),
at STED 0.1 and 0.5 bpvf; prints what it reached (each must land within [0.9, 1] x target;
with both, the binding one) and the group size.

    python3 bench/rate_control.py [NAME,NAME,...]   (default: the five of the Pareto table)
"""
import pathlib
import sys
import time

import numpy as np

import sac

DATA = pathlib.Path(__file__).resolve().parents[1].parent / "shared" / "data"
DEFAULT = "horse_collapse,pdance,chickencrossing,pjump,samba"


def main():
    for name in (sys.argv[1] if len(sys.argv) > 1 else DEFAULT).split(","):
        d = np.load(DATA / (name + ".npz"))
        faces, frames = d["faces"], d["frames"]
        for target in (dict(target_sted=0.02), dict(target_kg=0.5), dict(target_sted=0.02, target_kg=0.5),
                       dict(target_bpvf=2.0), dict(target_sted=0.1),
                       dict(target_bpvf=0.5)):
            t = time.perf_counter()
            r = sac.encode_with_details(faces, frames, **target)
            dt = time.perf_counter() - t
            info = sac.info(r.data)
            kg, st = sac.kg_error(frames, r.reconstruction), sac.sted(faces, frames, r.reconstruction)
            print("%s %s: bpvf %.3f  KG %.4f  STED %.4f  step %.4f  gop %d  %d passes, %.1f s"
                  % (name, target, info["bpvf"], kg, st, r.stats["step"], info["gop"], r.stats["rate_iterations"], dt),
                  flush=True)


if __name__ == "__main__":
    main()
