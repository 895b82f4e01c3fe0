"""The probe behind format 1.6's mixed references: how well each P-frame (every 8th frame) of an
animation is predicted from the anchor before it alone, and from a mix of it and the anchors
before that, the mix fitted per vertex to its 2-ring as predictive/predict.c's predict_mix does
(numpy, outside the codec: the true positions, optionally with uniform noise of +-noise steps
standing for the grid, the ring capped at 16 vertices decoded before v in a breadth-first order,
the affine fit with ridge 0.03 toward the rigid one).

    python3 bench/mix_probe.py ANIMATION STEP [--noise 0.3] [--mu 0.1]

Prints, per reference set, the RMS prediction error in steps and the fractions of vertices
more than 0.6 and 2 steps off (0.6: the dead zone of a P-frame's tangent axes).
"""
import argparse
import pathlib
from collections import deque

import numpy as np

DATA = pathlib.Path(__file__).resolve().parents[2] / "shared" / "data"
SETS = {"the anchor before": [8], "and 1 before it": [8, 16], "and 3 before it": [8, 16, 24, 32],
        "and 7 before it": [8, 16, 24, 32, 40, 48, 56, 64], "and 15 before it": list(range(8, 136, 8))}


def neighbour_sets(faces, n):
    """Each vertex's neighbours in the faces, as sets."""
    nb = [set() for _ in range(n)]
    for a, b, c in faces:
        nb[a] |= {b, c}
        nb[b] |= {a, c}
        nb[c] |= {a, b}
    return nb


def bfs_rank(nb):
    """Each vertex's place in a breadth-first order over the vertices (neighbours in index
    order, each component from its lowest vertex)."""
    n = len(nb)
    rank = -np.ones(n, int)
    count = 0
    for s in range(n):
        if rank[s] >= 0:
            continue
        q = deque([s])
        rank[s] = count
        count += 1
        while q:
            u = q.popleft()
            for w in sorted(nb[u]):
                if rank[w] < 0:
                    rank[w] = count
                    count += 1
                    q.append(w)
    return rank


def rings(faces, n, size=16):
    nb = neighbour_sets(faces, n)
    rank = bfs_rank(nb)
    ring, w = np.zeros((n, size), int), np.zeros((n, size))
    for v in range(n):
        first = [u for u in sorted(nb[v]) if rank[u] < rank[v]]
        second = []
        for u in sorted(nb[v]):
            for x in sorted(nb[u]):
                if x != v and rank[x] < rank[v] and x not in first and x not in second:
                    second.append(x)
        got = (first + second)[:size]
        ring[v, :len(got)] = got
        w[v, :len(got)] = 1
    return ring, w


def fit(P, Q, w, ridge=0.03):
    """Batched sac__local_fit: centroids and the ridge-regularized affine map (n, 3, 3)."""
    w = w.copy()
    w[w.sum(1) < 3, :3] = 1  # vertices without a ring: anything finite (left out below)
    ws = w.sum(1)[:, None]
    pc, qc = (w[:, :, None] * P).sum(1) / ws, (w[:, :, None] * Q).sum(1) / ws
    a, b = P - pc[:, None], Q - qc[:, None]
    H = np.einsum("nk,nkr,nkc->nrc", w, b, a)
    U, _, Vt = np.linalg.svd(H)
    D = np.ones((len(H), 3))
    D[:, 2] = np.sign(np.linalg.det(U @ Vt))
    R = U @ (D[:, :, None] * Vt)
    Pm = np.einsum("nk,nkr,nkc->nrc", w, a, a)
    lam = ridge * np.trace(Pm, axis1=1, axis2=2) / 3
    A = (H + lam[:, None, None] * R) @ np.linalg.inv(Pm + (lam[:, None, None] + 1e-12) * np.eye(3))
    return pc, qc, A


def load(animation, step, noise):
    """faces, the true frames, the frames with uniform noise of +-noise steps (the same seed
    every time) and the step's length: step mean edge lengths of frame 0."""
    d = np.load(DATA / (animation + ".npz"))
    faces, X0 = d["faces"].astype(np.int64), d["frames"].astype(np.float64)
    h = step * np.linalg.norm(X0[0][faces[:, 0]] - X0[0][faces[:, 1]], axis=1).mean()
    X = X0 + np.random.default_rng(1).uniform(-noise * h, noise * h, X0.shape) if noise else X0
    return faces, X0, X, h


def probe_parser(doc, noise):
    """The probes' command line: ANIMATION STEP [--noise N] (noise: the default)."""
    ap = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("animation")
    ap.add_argument("step", type=float, help="the grid step in mean edge lengths (the unit of the errors)")
    ap.add_argument("--noise", type=float, default=noise, help="uniform noise on the references and rings, in steps")
    return ap


def probe_setup(a):
    """faces, true frames, noisy frames, the step's length, each vertex's ring and its weights,
    and which vertices have a ring to fit (at least 4 vertices)."""
    faces, X0, X, h = load(a.animation, a.step, a.noise)
    ring, w = rings(faces, X0.shape[1])
    return faces, X0, X, h, ring, w, w.sum(1) >= 4


def main():
    ap = probe_parser(__doc__, 0.0)
    ap.add_argument("--mu", type=float, default=0.1, help="the pull toward the anchor before (SAC_PRED_MIX_PRIOR)")
    a = ap.parse_args()
    faces, X0, X, h, ring, w, ok = probe_setup(a)
    t, n, _ = X0.shape
    errs = {k: [] for k in SETS}
    for f in range(16, t, 8):
        cache = {}
        for name, offs in SETS.items():
            preds, res = [], []
            for r in (f - o for o in offs if f - o >= 0):
                if r not in cache:
                    P, Q = X[r][ring], X[f][ring]
                    pc, qc, A = fit(P, Q, w)
                    cache[r] = (qc + np.einsum("nrc,nc->nr", A, X[r] - pc),
                                (qc[:, None] + np.einsum("nrc,nkc->nkr", A, P - pc[:, None]) - Q) * w[:, :, None])
                preds.append(cache[r][0])
                res.append(cache[r][1])
            P = np.stack(preds, 1)
            k = len(preds)
            if k == 1:
                pv = P[:, 0]
            else:  # geometry/mix.c: beta = e0 + Z c, (Z^T G Z + mu I) c = -Z^T G e0
                E = np.stack(res, 1).reshape(n, k, -1)
                G = np.einsum("nkm,njm->nkj", E, E)
                Z = np.zeros((k, k - 1))
                for j in range(1, k):
                    Z[0, j - 1], Z[j, j - 1] = -1, 1
                mu = a.mu * np.trace(G, axis1=1, axis2=2)[:, None, None] / k + 1e-30
                c = np.linalg.solve(Z.T @ G @ Z + mu * np.eye(k - 1), -(Z.T @ G[:, :, :1]))[..., 0]
                pv = np.einsum("nk,nkr->nr", np.eye(k)[0] + c @ Z.T, P)
            errs[name].append(np.linalg.norm(pv - X0[f], axis=1)[ok] / h)
    print("%s, step %g, noise %g steps, mu %g: %d P-frames" % (a.animation, a.step, a.noise, a.mu, len(errs["the anchor before"])))
    for name, v in errs.items():
        e = np.concatenate(v)
        print("  %-18s RMS %.3f steps, > 0.6: %.3f, > 2: %.3f" % (name, np.sqrt((e ** 2).mean()), (e > 0.6).mean(), (e > 2).mean()))


if __name__ == "__main__":
    main()
