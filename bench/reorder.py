"""What an order-free stream saves: the default mode aimed at STED 0.02 and 0.1 with the input's
order kept and with reorder=True (vertices renumbered, faces in a traversal order; the error
measured in the input's order through the encoder's vertex map).

    python3 bench/reorder.py [NAME,NAME,...]   (default: the five of the Pareto table)
"""
import pathlib
import sys

import numpy as np

import sac

DATA = pathlib.Path(__file__).resolve().parents[1].parent / "shared" / "data"
DEFAULT = "horse_collapse,pdance,pjump,chickencrossing,samba"


def main():
    print("| animation | target STED | order kept: bpvf (KG %, STED) | reorder: bpvf (KG %, STED) |")
    print("|---|---|---|---|")
    for name in (sys.argv[1] if len(sys.argv) > 1 else DEFAULT).split(","):
        with np.load(DATA / (name + ".npz")) as z:
            faces, frames = z["faces"], z["frames"]
        t, n, _ = frames.shape
        for target in (0.02, 0.1):
            row = [name, target]
            for reorder in (False, True):
                r = sac.encode_with_details(faces, frames, target_sted=target, reorder=reorder)
                rec = r.reconstruction[:, r.stats["vertex_map"]] if reorder else r.reconstruction
                row += [len(r.data) * 8 / (t * n), sac.kg_error(frames, rec), sac.sted(faces, frames, rec)]
            print("| %s | %.2f | %.3f (%.2f, %.4f) | %.3f (%.2f, %.4f) |" % tuple(row), flush=True)


if __name__ == "__main__":
    main()
