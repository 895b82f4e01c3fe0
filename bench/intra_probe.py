"""What frame 0's position coder could gain: the parallelogram residuals of coding/mesh_positions.c
(the same breadth-first order over triangles and the same rounded mean of the parallelograms)
on frame 0 snapped to the predictive mode's intra grid (step / 4), costed as static
Exp-Golomb entropies: per (prediction kind, axis) as the coder's models are; the residual in a
local frame instead (the shared edge, across it in the triangle's plane, its normal); and that
with contexts of the decoded neighbours' residual sizes (quintiles). An estimate, outside the
codec: measured for libsac 0.7.1 (bench/README.md).

    python3 bench/intra_probe.py ANIMATION STEP
"""
import argparse
from collections import defaultdict, deque

import numpy as np

from mix_probe import load


def traversal(faces, n):
    vt = defaultdict(list)
    for t, f in enumerate(faces):
        for v in f:
            vt[v].append(t)
    rank, order, seen = -np.ones(n, np.int64), [], np.zeros(len(faces), bool)
    for seed in range(len(faces)):
        if seen[seed]:
            continue
        seen[seed] = True
        q = deque([seed])
        while q:
            for v in faces[q.popleft()]:
                if rank[v] < 0:
                    rank[v] = len(order)
                    order.append(v)
                    for t in vt[v]:
                        if not seen[t]:
                            seen[t] = True
                            q.append(t)
    return vt, rank, order


def eg_bits(a):
    """Static cost of adaptive Exp-Golomb: the entropy of the bit-length classes, the mantissa
    bits and a sign per non-zero value."""
    m = np.abs(a)
    k = np.floor(np.log2(m + 1)).astype(int)
    _, c = np.unique(k, return_counts=True)
    return -(c * np.log2(c / c.sum())).sum() + k.sum() + (m > 0).sum()


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("animation")
    ap.add_argument("step", type=float, help="the inter-coded frames' grid step in mean edge lengths")
    a = ap.parse_args()
    faces, frames, _, h = load(a.animation, a.step / 4, 0)
    X = frames[0]
    n = len(X)
    Q = np.floor((X - X.min(0)) / h + 0.5).astype(np.int64)
    vt, rank, order = traversal(faces, n)
    opposite = defaultdict(list)
    for f in faces:
        for c in range(3):
            opposite[tuple(sorted((f[(c + 1) % 3], f[(c + 2) % 3])))].append(f[c])
    res, loc, kind, ctx, size = [], [], [], [], np.zeros(n)
    for rv, v in enumerate(order):
        paras, frames, nb = [], [], set()
        for t in vt[v]:
            f = list(faces[t])
            c = f.index(v)
            x, y = f[(c + 1) % 3], f[(c + 2) % 3]
            nb |= {u for u in (x, y) if rank[u] < rv}
            if rank[x] < rv and rank[y] < rv:
                for o in opposite[tuple(sorted((x, y)))]:
                    if o != v and rank[o] < rv:
                        paras.append(Q[x] + Q[y] - Q[o])
                        frames.append((Q[y] - Q[x], np.cross(Q[y] - Q[x], Q[o] - Q[x])))
                        break
        if paras:
            p, k = np.floor(np.mean(paras, 0) + 0.5).astype(np.int64), 0
        elif nb:
            p, k = np.floor(np.mean([Q[u] for u in nb], 0) + 0.5).astype(np.int64), 1
        else:
            p, k = (Q[order[rv - 1]] if rv else np.zeros(3, np.int64)), 2
        r = Q[v] - p
        res.append(r)
        kind.append(k)
        if paras:
            e, nn = (np.asarray(x, float) for x in frames[0])
            e, nn = e / np.linalg.norm(e), nn / (np.linalg.norm(nn) + 1e-30)
            loc.append(np.round([e @ r, np.cross(nn, e) @ r, nn @ r]))
        else:
            loc.append(r.astype(float))
        size[v] = np.abs(r).sum()
        ctx.append(np.mean([size[u] for u in nb]) if nb else -1)
    res, loc, kind, ctx = np.array(res), np.array(loc).astype(np.int64), np.array(kind), np.array(ctx)
    q = np.quantile(ctx[ctx >= 0], [0.2, 0.4, 0.6, 0.8])
    band = np.where(ctx < 0, 5, np.searchsorted(q, ctx))

    def cost(r, keys):
        return sum(eg_bits(r[keys == key][:, ax]) for key in np.unique(keys) for ax in range(3)) / 8

    print("%s frame 0: %d vertices, intra step %.4g mean edge lengths; parallelogram residual std "
          "(edge, across, normal) %s, (x, y, z) %s" % (a.animation, n, a.step / 4,
                                                      np.round(loc[kind == 0].std(0), 1), np.round(res[kind == 0].std(0), 1)))
    for name, r, keys in (("xyz per kind (the coder)", res, kind), ("local frame", loc, kind),
                          ("local frame + neighbour contexts", loc, kind * 10 + band)):
        print("  %-34s %8.0f bytes" % (name, cost(r, keys)))


if __name__ == "__main__":
    main()
