"""Would a low-rank model beat the predictive mode? Three measurements, outside the codec
(numpy; libsac only for the metrics), made for horse_collapse, where the default mode is
furthest from the goal of 1.0 bpvf at STED <= 0.02, KG <= 0.5 % (bench/README.md):

1. truncation: temporal PCA with K eigen-shapes (frames as samples, Alexa & Mueller) and
   with K eigen-trajectories (vertices as samples, Vasa's Coddyac), unquantized: KG and STED;
2. coded PCA: the mean shape and the K eigen-shapes (each scaled by its singular value over
   sqrt(frames), so their coefficients have unit RMS) coded as fields over the mesh by the
   predictive mode's own recipe: breadth-first order, each vertex predicted by the mean of its
   decoded neighbours, closed-loop rounding on a grid of step q (the mean shape q / 4, as the
   predictive mode's frame 0) with a dead zone, the aim moved by part of the decoded
   neighbours' error (the mode's drift following), costed as each channel's static entropy;
   coefficients refitted to the decoded basis, 16 bits each. The connectivity is not counted
   (the traversal coder's 2.6 bits per vertex, 0.05 bpvf, would come on top);
3. B-frame prediction: every frame between the anchors (every 8th frame and the last) from
   the true anchors, by linear interpolation and by a fit in a trajectory subspace learned
   from the whole clip (an oracle: no bits for the basis, no quantization): RMS in mean edges.

    python3 bench/lowrank_probe.py [ANIMATION] [--ks 8,10,12] [--steps 0.03,0.06]
"""
import argparse

import numpy as np

from mix_probe import bfs_rank, load, neighbour_sets

import sac

FOLLOW, DEADZONE = 0.85, 0.6  # predictive/predict.c's SAC_PRED_DRIFT_FOLLOW and SAC_PRED_DEADZONE


def entropy_bits(q):
    _, c = np.unique(q, return_counts=True)
    return float(-(c * np.log2(c / c.sum())).sum())


def code_fields(fields, step, nb, order):
    """fields: (n, C). The decoded fields and their bits (static entropy per channel)."""
    dec, done = np.zeros_like(fields), np.zeros(len(fields), bool)
    q = np.zeros(fields.shape, np.int64)
    for v in order:
        m = nb[v][done[nb[v]]]
        pred = dec[m].mean(0) if len(m) else np.zeros(fields.shape[1])
        goal = fields[v] + (FOLLOW * (dec[m] - fields[m]).mean(0) if len(m) else 0.0)
        d = (goal - pred) / step
        q[v] = np.where(np.abs(d) < DEADZONE, 0, np.round(d))
        dec[v] = pred + q[v] * step
        done[v] = True
    return dec, sum(entropy_bits(q[:, c]) for c in range(q.shape[1]))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("animation", nargs="?", default="horse_collapse")
    ap.add_argument("--ks", default="8,10,12")
    ap.add_argument("--steps", default="0.03,0.06", help="q, in mean edge lengths")
    args = ap.parse_args()
    faces, X, _, e = load(args.animation, 1.0, 0.0)  # e: one mean edge length
    t, n, _ = X.shape
    A = X.reshape(t, 3 * n)
    mu = A.mean(0)
    _, S, Vt = np.linalg.svd(A - mu, full_matrices=False)
    B = X.transpose(1, 0, 2).reshape(n, 3 * t)
    mb = B.mean(0)
    _, _, V2 = np.linalg.svd(B - mb, full_matrices=False)

    print("1. truncation, unquantized: K, then KG %, STED of the eigen-shapes and of the eigen-trajectories")
    for k in [4, 6, 8, 10, 12, 16, 20, 24, 32]:
        cells = []
        if k < t:
            c = (A - mu) @ Vt[:k].T
            R = (mu + c @ Vt[:k]).reshape(t, n, 3)
            cells.append("shapes %.3f %.4f" % (sac.kg_error(X, R), sac.sted(faces, X, R)))
        R = (mb + ((B - mb) @ V2[:k].T) @ V2[:k]).reshape(n, t, 3).transpose(1, 0, 2)
        cells.append("trajectories %.3f %.4f" % (sac.kg_error(X, R), sac.sted(faces, X, R)))
        print("  K %2d: %s" % (k, "; ".join(cells)), flush=True)

    print("2. coded PCA (bits per vertex and frame without the connectivity; KG %, STED)")
    nb = [np.array(sorted(s), dtype=np.int64) for s in neighbour_sets(faces, n)]
    order = np.argsort(bfs_rank(nb))
    for q in [float(s) for s in args.steps.split(",")]:
        mean_dec, mean_bits = code_fields(mu.reshape(n, 3), q * e / 4, nb, order)
        for k in [int(s) for s in args.ks.split(",")]:
            basis = (S[:k, None] * Vt[:k]).reshape(k, n, 3).transpose(1, 0, 2).reshape(n, 3 * k) / np.sqrt(t)
            bdec, bbits = code_fields(basis, q * e, nb, order)
            Bq = bdec.reshape(n, k, 3).transpose(1, 0, 2).reshape(k, 3 * n)
            coef, *_ = np.linalg.lstsq(Bq.T, (A - mean_dec.reshape(-1)).T, rcond=None)
            R = (mean_dec.reshape(-1) + coef.T @ Bq).reshape(t, n, 3)
            bits = mean_bits + bbits + 16 * k * t
            print("  q %.3f K %2d: %.3f bpvf (mean shape %.1f, basis %.1f bits per vertex), KG %.3f, STED %.4f"
                  % (q, k, bits / (n * t), mean_bits / n, bbits / n, sac.kg_error(X, R), sac.sted(faces, X, R)),
                  flush=True)

    print("3. the frames between anchors from the true anchors: RMS in mean edge lengths")
    anchors = sorted(set(range(0, t, 8)) | {t - 1})
    rest = [f for f in range(t) if f not in anchors]
    L = X.copy()
    for f in rest:
        i = np.searchsorted(anchors, f) - 1
        a, b = anchors[i], anchors[i + 1]
        L[f] = X[a] + (f - a) / (b - a) * (X[b] - X[a])
    print("  linear interpolation: %.4f" % (np.sqrt(((L[rest] - X[rest]) ** 2).mean()) / e))
    cols = np.array([3 * f + c for f in anchors for c in range(3)])
    for k in [8, 12, 16]:
        coef, *_ = np.linalg.lstsq(V2[:k][:, cols].T, (B - mb)[:, cols].T, rcond=None)
        P = (mb + coef.T @ V2[:k]).reshape(n, t, 3).transpose(1, 0, 2)
        print("  trajectory subspace, K %d (oracle): %.4f" % (k, np.sqrt(((P[rest] - X[rest]) ** 2).mean()) / e))


if __name__ == "__main__":
    main()
