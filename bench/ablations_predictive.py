"""Ablations of the predictive mode: each technique of the default encoder removed on its own,
and the 0.1.0 and 0.2.0 encoders, as the bpvf where STED reaches 0.02 (log-log interpolation
of a step sweep; KG at that point beside it).

    python3 bench/ablations_predictive.py [--animations a,b] [--out FILE] [--jobs N] [--sted 0.1]
    python3 bench/ablations_predictive.py --steps 0.02,0.1 --variants "default;1.3 residual coder"

--sted sets the STED the rates are read at (default 0.02, the Pareto table's target; 0.1 is the
loosest level of the quality ladder, where the step sweep is scaled up 5 times). --steps gives
each variant's runs at those steps (in mean edge lengths) instead: bpvf, KG and STED per run, no
interpolation; for entropy-coder variants, which decode to the same frames at the same step,
the bpvf ratio at one step is the whole comparison.

The encoder's constants are the experimental sac_tuning (sac.h, SAC_EXPERIMENTAL; Python:
encode(..., tuning={...})) and the techniques with an option are options, so every variant
runs on the one library, and every variant's stream is decoded by it and checked against its
encoder's reconstruction.
"""
import argparse
import concurrent.futures
import json
import os
import pathlib
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
STEPS = (0.008, 0.011, 0.015, 0.02, 0.028, 0.035, 0.045, 0.06)

#: name, encode options (tuning: sac_tuning's constants), what it shows[, reorder]
VARIANTS = [
    ("default", {}, "the default encoder (gop 8, the order kept; at a fixed step the vertex steps are off)"),
    ("no temporal filter", {"temporal_filter": False}, "the output is the frames as decoded"),
    ("breadth-first order", {"tuning": {"most_decoded_order": 0}}, "the vertices coded breadth-first"),
    ("equal ring weights", {"tuning": {"near_weight": 0}},
     "a ring's decoded neighbours weigh as much as the rest of the 2-ring"),
    ("no distance weights", {"tuning": {"distance_weight": 0}},
     "a ring vertex's weight does not fall with its distance from the vertex"),
    ("no component links", {"component_links": False}, "a component's first vertices predicted from its own surface"),
    ("no mixed references", {"mixed_refs": 0}, "every frame predicted from its references alone"),
    ("order-free", {}, "reorder: the traversal connectivity coder", 1),
    ("1.3 residual coder", {"tuning": {"residual_coder": 0}},
     "the models start afresh in every frame, no sign contexts"),
    ("triangle list", {"tuning": {"keep_orders_traversal": 0}}, "the order kept as the triangle list, never connectivity 3"),
    ("frame 0 on the inter grid", {"tuning": {"intra_shift": 0}}, "intra shift 0"),
    ("frame 0 twice as fine", {"tuning": {"intra_shift": 1}}, "intra shift 1 (the default: 2, four times as fine)"),
    ("gop 16", {"gop": 16}, "the group the encoder takes from a step of 0.2 on"),
    ("rigid fit only", {"fits": 1}, "fits 1: the rigid local fit alone"),
    ("no B-frames", {"gop": 1}, "gop 1: P-frames only"),
    ("B dead zone x1", {"tuning": {"b_dead_zone_scale": 1.0, "leaf_dead_zone_scale": 1.0}},
     "B-frames with the P-frames' dead zone"),
    ("leaf dead zone x2.5", {"tuning": {"leaf_dead_zone_scale": 2.5}},
     "the B-frames no frame refers to with the others' dead zone"),
    ("no drift following", {"tuning": {"drift_follow": 0.0}}, "the encoder aims at the input itself"),
    ("no drift cap", {"drift_max": 1e9}, "drift following without its 3-step cap"),
    ("0.1.0 encoder", {"gop": 1, "fits": 1, "mixed_refs": 0, "component_links": False, "temporal_filter": False,
                       "tuning": {"drift_follow": 0.0, "dead_zone": 0.75, "intra_shift": 0, "keep_orders_traversal": 0,
                                  "most_decoded_order": 0, "near_weight": 0, "distance_weight": 0}},
     "none of the above: the encoder of libsac 0.1.0"),
]

CHILD = r'''
import json, sys, numpy as np, sac
name, opts, steps = sys.argv[1], json.loads(sys.argv[2]), [float(s) for s in sys.argv[3].split(",")]
reorder = bool(int(sys.argv[5]))
opts.setdefault("gop", 8)
d = np.load(sys.argv[4]); F, X = d["faces"], d["frames"]
t, n, _ = X.shape
out = []
for s in steps:
    r = sac.encode_with_details(F, X, step=s, reorder=reorder, backend="cpu", **opts)
    _, dec = sac.decode(r.data, backend="cpu")
    assert np.array_equal(dec, r.reconstruction)
    rec = r.reconstruction[:, r.stats["vertex_map"]] if reorder else r.reconstruction  # the input's order
    out.append((s, len(r.data) * 8 / (t * n), sac.kg_error(X, rec), sac.sted(F, X, rec)))
print(json.dumps(out))
'''


def at_sted(points, target=0.02):
    import numpy as np
    pts = sorted(points, key=lambda p: p[3])
    st = np.log([p[3] for p in pts])
    if not (st[0] <= np.log(target) <= st[-1]):
        return None, None
    b = np.exp(np.interp(np.log(target), st, np.log([p[1] for p in pts])))
    kg = np.exp(np.interp(np.log(target), st, np.log([p[2] for p in pts])))
    return b, kg


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--animations", default="horse_collapse,pdance,pjump,chickencrossing,samba")
    ap.add_argument("--out", default=None, help="also write the table (markdown) here")
    ap.add_argument("--variants", default=None, help="only these variants (names separated by semicolons)")
    ap.add_argument("--jobs", type=int, default=1, help="sweeps run at once (default 1)")
    ap.add_argument("--sted", type=float, default=0.02, help="the STED the rates are read at (default 0.02)")
    ap.add_argument("--steps", default=None, help="runs at these steps only (comma-separated), no interpolation")
    a = ap.parse_args()
    steps = [float(s) for s in a.steps.split(",")] if a.steps else [s * a.sted / 0.02 for s in STEPS]
    names = a.animations.split(",")
    global VARIANTS
    if a.variants:
        VARIANTS = [v for v in VARIANTS if v[0] in a.variants.split(";")]
    res = {}

    def sweep(job):
        anim, vname, opts, reorder = job
        env = dict(os.environ, PYTHONPATH=str(ROOT / "python"))
        p = subprocess.run([sys.executable, "-c", CHILD, anim, json.dumps(opts), ",".join(map(str, steps)),
                            str(DATA / (anim + ".npz")), str(reorder)], env=env, capture_output=True,
                           text=True, check=True)
        if a.steps:
            res[(anim, vname)] = json.loads(p.stdout)
            return
        res[(anim, vname)] = b, kg = at_sted(json.loads(p.stdout), a.sted)
        print("%-16s %-24s %s" % (anim, vname, "%.3f bpvf, KG %.3f %%" % (b, kg) if b else "STED %g outside the sweep"
                                  % a.sted), flush=True)

    jobs = [(anim, v[0], v[1], v[3] if len(v) > 3 else 0) for anim in names for v in VARIANTS]
    with concurrent.futures.ThreadPoolExecutor(max(1, a.jobs)) as pool:
        list(pool.map(sweep, jobs))
    if a.steps:
        lines = ["bpvf (KG %, STED) at each step:", "",
                 "| variant | step | " + " | ".join(names) + " |", "|---|---" + "|---" * len(names) + "|"]
        for vname, *_ in VARIANTS:
            for i, s in enumerate(steps):
                cells = ["%.4f (%.3f, %.5f)" % tuple(res[(anim, vname)][i][1:]) for anim in names]
                lines.append("| %s | %g | %s |" % (vname, s, " | ".join(cells)))
        print("\n".join(lines))
        if a.out:
            pathlib.Path(a.out).write_text("\n".join(lines) + "\n")
        return
    lines = ["bpvf at STED %g (KG %% there), each technique removed on its own from the default encoder:" % a.sted, "",
             "| variant | what | " + " | ".join(names) + " |", "|---|---" + "|---" * len(names) + "|"]
    for vname, _, what, *_ in VARIANTS:
        cells = []
        for anim in names:
            b, kg = res[(anim, vname)]
            cells.append("%.3f (%.2f)" % (b, kg) if b else "-")
        lines.append("| %s | %s | %s |" % (vname, what, " | ".join(cells)))
    table = "\n".join(lines) + "\n"
    print(table)
    if a.out:
        pathlib.Path(a.out).write_text(table)


if __name__ == "__main__":
    main()
