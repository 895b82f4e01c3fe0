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

The encoder-only techniques are compile-time constants (libsac/src/predictive/predict.c,
encode_predictive.c), so each variant is a real build of the library, with -D overrides, in
/tmp/sac_ablate/NAME; the frame structure (gop) and the local fits tried (fits) are run-time
options. Every variant's streams are decoded by that variant and checked against its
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

#: name, -D overrides, gop, fits, what it shows[, reorder]
VARIANTS = [
    ("default", {}, 8, 0, "the default encoder (format 1.9, gop 8, the order kept; at a fixed step the vertex steps are off)"),
    ("no temporal filter", {"SAC_POSTFILTER_DEFAULT": 0}, 8, 0,
     "temporal_filter -1: the output is the frames as decoded (format 1.7; libsac 0.9.0 filters it)"),
    ("breadth-first order", {"SAC_PRED_ORDER_MOST_DECODED_DEFAULT": 0}, 8, 0,
     "the vertices coded breadth-first, as in formats 1.0 to 1.6 (libsac 0.8.0: most decoded first)"),
    ("equal ring weights", {"SAC_PRED_NEAR_DEFAULT": 0}, 8, 0,
     "a ring's decoded neighbours weigh as much as the rest of the 2-ring, as in formats 1.0 to 1.6"),
    ("no distance weights", {"SAC_PRED_DIST_DEFAULT": 0}, 8, 0,
     "a ring vertex's weight does not fall with its distance from the vertex (format 1.7 has it)"),
    ("no component links", {"SAC_PRED_LINKS_DEFAULT": 0}, 8, 0,
     "component_links -1: a component's first vertices predicted from its own surface alone (format 1.6)"),
    ("no mixed references", {"SAC_PRED_MORE": 0}, 8, 0,
     "mixed_refs -1: every frame predicted from its references alone (libsac 0.6.1's predictor)"),
    ("order-free", {}, 8, 0, "reorder: the traversal connectivity coder (format 1.3)", 1),
    ("1.3 residual coder", {"SAC_PRED_CODER": 0}, 8, 0,
     "format 1.3's residual coder: the models start afresh in every frame, no sign contexts"),
    ("triangle list", {"SAC_PRED_FACE_ORDER": 0}, 8, 0,
     "libsac 0.5.0's connectivity for the order kept: always the triangle list, never connectivity 3"),
    ("frame 0 on the inter grid", {"SAC_PRED_INTRA_SHIFT": 0}, 8, 0, "intra shift 0: frame 0 as in format 1.2"),
    ("frame 0 twice as fine", {"SAC_PRED_INTRA_SHIFT": 1}, 8, 0,
     "intra shift 1, as libsac 0.4.0 and 0.5.0 wrote (0.6.0: 2, four times as fine)"),
    ("gop 16", {}, 16, 0, "the group the encoder takes from a step of 0.2 on"),
    ("rigid fit only", {}, 8, 1, "fits 1: the rigid local fit alone, the predictor (and encoder) of libsac 0.2.0"),
    ("no B-frames", {}, 1, 0, "gop 1: P-frames only"),
    ("B dead zone x1", {"SAC_PRED_B_DEADZONE_SCALE": 1.0, "SAC_PRED_B_LEAF_DEADZONE_SCALE": 1.0}, 8, 0,
     "B-frames with the P-frames' dead zone"),
    ("leaf dead zone x2.5", {"SAC_PRED_B_LEAF_DEADZONE_SCALE": 2.5}, 8, 0,
     "the B-frames no frame refers to with the others' dead zone (libsac 0.6.0)"),
    ("no drift following", {"SAC_PRED_DRIFT_FOLLOW": 0.0}, 8, 0, "the encoder aims at the input itself"),
    ("no drift cap", {"SAC_PRED_DRIFT_MAX": 1e9}, 8, 0, "drift following without its 3-step cap"),
    ("0.1.0 encoder", {"SAC_PRED_DRIFT_FOLLOW": 0.0, "SAC_PRED_DEADZONE": 0.75, "SAC_PRED_INTRA_SHIFT": 0,
                       "SAC_PRED_FACE_ORDER": 0, "SAC_PRED_MORE": 0, "SAC_PRED_ORDER_MOST_DECODED_DEFAULT": 0,
                       "SAC_PRED_LINKS_DEFAULT": 0, "SAC_PRED_NEAR_DEFAULT": 0,
                       "SAC_PRED_DIST_DEFAULT": 0, "SAC_POSTFILTER_DEFAULT": 0}, 1, 1,
     "none of the above: the encoder of libsac 0.1.0"),
]

CHILD = r'''
import json, sys, numpy as np, sac
name, gop, steps = sys.argv[1], int(sys.argv[2]), [float(s) for s in sys.argv[3].split(",")]
fits, reorder = int(sys.argv[5]), bool(int(sys.argv[6]))
d = np.load(sys.argv[4]); F, X = d["faces"], d["frames"]
t, n, _ = X.shape
out = []
for s in steps:
    r = sac.encode_with_details(F, X, step=s, gop=gop, fits=fits, reorder=reorder, backend="cpu")
    _, dec = sac.decode(r.data, backend="cpu")
    assert np.array_equal(dec, r.reconstruction)
    rec = r.reconstruction[:, r.stats["vertex_map"]] if reorder else r.reconstruction  # the input's order
    out.append((s, len(r.data) * 8 / (t * n), sac.kg_error(X, rec), sac.sted(F, X, rec)))
print(json.dumps(out))
'''


def build(name, defines):
    if not defines:
        return ROOT / "build" / "libsac" / "libsac.so"
    d = pathlib.Path("/tmp/sac_ablate") / name.replace(" ", "_").replace(".", "")
    args = " ".join("-D%s=%r" % (k, v) for k, v in defines.items())
    if not (d / "build.ninja").exists():
        subprocess.run(["meson", "setup", str(d), str(ROOT), "-Dc_args=" + args, "-Dopencl=disabled"],
                       check=True, stdout=subprocess.DEVNULL)
    subprocess.run(["meson", "compile", "-C", str(d), "sac"], check=True, stdout=subprocess.DEVNULL)
    return d / "libsac" / "libsac.so"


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
    libs = {v[0]: build(v[0], v[1]) for v in VARIANTS}
    res = {}

    def sweep(job):
        anim, vname, gop, fits, reorder = job
        env = dict(os.environ, SAC_LIBRARY=str(libs[vname]), PYTHONPATH=str(ROOT / "python"))
        p = subprocess.run([sys.executable, "-c", CHILD, anim, str(gop), ",".join(map(str, steps)),
                            str(DATA / (anim + ".npz")), str(fits), str(reorder)], env=env, capture_output=True,
                           text=True, check=True)
        if a.steps:
            res[(anim, vname)] = json.loads(p.stdout)
            return
        res[(anim, vname)] = b, kg = at_sted(json.loads(p.stdout), a.sted)
        print("%-16s %-24s %s" % (anim, vname, "%.3f bpvf, KG %.3f %%" % (b, kg) if b else "STED %g outside the sweep"
                                  % a.sted), flush=True)

    jobs = [(anim, v[0], v[2], v[3], v[5] if len(v) > 5 else 0) for anim in names for v in VARIANTS]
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
    for vname, _, _, _, what, *_ in VARIANTS:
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
