"""What keeping the input's order would cost on top of the traversal coder (a design probe for
a "vertex order kept, faces free" option; nothing in the codec uses it yet).

    python3 bench/permutation_cost.py [NAME,NAME,...]   (default: the five of the Pareto table)

For each animation: the traversal coder's vertex order (an order-free encode's vertex map),
and the bits per vertex an adaptive Exp-Golomb coder would need, at best, to send the input's
vertex index of each vertex in that order as a delta from the one before: the empirical
entropy of the delta's (zero, class) symbol, plus a sign and the class's mantissa bits. Then
the same for the faces (the input's face index of each face in the traversal's order, as a
delta, and the rotation of its three vertices), which keeping the face order would add.
"""
import pathlib
import sys
from collections import defaultdict

import numpy as np

import sac

DATA = pathlib.Path(__file__).resolve().parents[1].parent / "shared" / "data"
DEFAULT = "horse_collapse,pdance,pjump,chickencrossing,samba"


def delta_bits(seq):
    """Bits per entry of seq coded as deltas by an ideal adaptive Exp-Golomb coder."""
    d = np.diff(np.concatenate([[0], seq]))
    mag = np.abs(d)
    nz = mag > 0
    k = np.zeros(len(d), int)
    k[nz] = np.floor(np.log2(mag[nz])).astype(int)
    _, cnt = np.unique(np.where(nz, k + 1, 0), return_counts=True)
    p = cnt / cnt.sum()
    return -(p * np.log2(p)).sum() + nz.mean() + (k * nz).mean()


def main():
    print("| animation | vertices | vertex order: bits/vertex | face order: bits/face | rotation: bits/face | faces and rotation: bits/vertex |")
    print("|---|---|---|---|---|---|")
    for name in (sys.argv[1] if len(sys.argv) > 1 else DEFAULT).split(","):
        d = np.load(DATA / (name + ".npz"))
        faces, frames = d["faces"], d["frames"][:2]
        res = sac.encode_with_details(faces, frames, step=0.5, reorder=True, backend="cpu")
        vmap = np.asarray(res.stats["vertex_map"])  # input vertex -> coder's vertex
        n = len(vmap)
        inv = np.empty(n, np.int64)
        inv[vmap] = np.arange(n)
        coded_faces, _ = sac.decode(res.data, backend="cpu")
        by_set = defaultdict(list)
        for j, f in enumerate(faces):
            by_set[tuple(sorted(f))].append(j)
        fid = np.empty(len(coded_faces), np.int64)
        rot = np.empty(len(coded_faces), int)
        for j, f in enumerate(inv[coded_faces]):
            o = by_set[tuple(sorted(f))].pop(0)
            fid[j] = o
            rot[j] = list(faces[o]).index(f[0])
        _, c = np.unique(rot, return_counts=True)
        p = c / c.sum()
        h_rot = -(p * np.log2(p)).sum()
        fb = delta_bits(fid)
        print("| %s | %d | %.1f | %.1f | %.2f | %.1f |" % (name, n, delta_bits(inv), fb, h_rot,
                                                          (fb + h_rot) * len(faces) / n), flush=True)


if __name__ == "__main__":
    main()
