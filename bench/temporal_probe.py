"""Would a B-frame gain from a polynomial in time over more references than its two? Each
B-frame of a gop-8 grid is predicted from the local fits of its references (mix_probe.py's
fits, the true positions with uniform noise of +-noise steps standing for the decoded ones),
combined with Lagrange weights over the nodes: linear (its two references, what
predictive/predict.c does), cubic (and one more on each side, at the same spacing) and quadratic
(one more on one side). Measured for libsac 0.7.1 (bench/README.md): no gain once the fits
follow the decoded ring.

    python3 bench/temporal_probe.py ANIMATION STEP [--noise 0.5]

Prints, per spacing (1: the leaves, 2 and 4: the referenced B-frames), the RMS error in steps.
"""
import numpy as np

from mix_probe import fit, probe_parser, probe_setup

STENCILS = [("linear", [-1, 1]), ("cubic", [-3, -1, 1, 3]), ("quadratic, left", [-3, -1, 1]),
            ("quadratic, right", [-1, 1, 3])]


def lagrange(nodes, x):
    return [np.prod([(x - b) / (a - b) for b in nodes if b != a]) for a in nodes]


def main():
    a = probe_parser(__doc__, 0.5).parse_args()
    faces, X0, X, h, ring, w, ok = probe_setup(a)
    t = len(X0)
    print("%s, step %g, noise %g steps" % (a.animation, a.step, a.noise))
    for spacing in (1, 2, 4):
        errs = {k: [] for k, _ in STENCILS}
        for m in range(3 * spacing, t - 3 * spacing, 2 * spacing):
            cache = {}

            def pred(r):
                if r not in cache:
                    pc, qc, A = fit(X[r][ring], X[m][ring], w)
                    cache[r] = qc + np.einsum("nrc,nc->nr", A, X[r] - pc)
                return cache[r]

            for k, nodes in STENCILS:
                p = sum(wt * pred(m + spacing * o) for wt, o in zip(lagrange(nodes, 0), nodes))
                errs[k].append(np.linalg.norm(p - X0[m], axis=1)[ok] / h)
        print("  spacing %d: " % spacing + ", ".join("%s RMS %.3f" % (k, np.sqrt((np.concatenate(v) ** 2).mean()))
                                                     for k, v in errs.items()))


if __name__ == "__main__":
    main()
