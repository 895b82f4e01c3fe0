"""The rate-controlled rows of bench/rd.py's sac grid alone: the encoder's rate control aimed at
each STED of the quality ladder (and, at the two loosest levels, without the drift cap), for
one stream kind, appended to a CSV with rd.py's columns (a rerun skips the rows it has).

    python3 bench/ladder.py OUT.csv [--kind kept|free|faces] [--animations a,b] [--kg 0.5]
                                    [--cell 0.02,0.5[;0.1,5]] [--cell-nocap] [--no-ladder]
                                    [--drift-max 1.5[,2]]

--kind: kept (the default options, both orders kept), free (reorder=True), faces
(reorder="faces"). --kg adds a target_kg run per animation (the Pareto cell needs KG <= 0.5 %
too, which a STED target does not promise). --cell STED,KG adds one run with both error targets
(libsac 0.6.1: the largest step that meets both, the Pareto cell in one run; several cells
separated by ";"), --cell-nocap the same runs with drift_max=inf too (cheaper at loose levels,
where a STED target alone lets KG pass the level's bound); --no-ladder runs only the --kg and
--cell rows; --drift-max runs the --cell rows with each of the given caps instead of the
encoder's own choice (the sweeps of bench/README.md's libsac 0.7.1). Run it from a frozen copy of the tree with
SAC_LIBRARY and PYTHONPATH set to compare builds; bench/README.md has what it measured.
"""
import argparse
import csv
import pathlib
import sys
import time

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
import rd  # noqa: E402
from peers import libsac  # noqa: E402

KINDS = {"kept": {}, "free": {"reorder": True}, "faces": {"reorder": "faces"}}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("out")
    ap.add_argument("--kind", default="kept", choices=sorted(KINDS))
    ap.add_argument("--animations", default="horse_collapse,pdance,pjump,chickencrossing,samba")
    ap.add_argument("--kg", default="", help="comma-separated target_kg values to add")
    ap.add_argument("--cell", default="", help="STED,KG: one run with both error targets")
    ap.add_argument("--cell-nocap", action="store_true", help="the --cell runs also with drift_max=inf")
    ap.add_argument("--no-ladder", action="store_true", help="only the --kg and --cell rows")
    ap.add_argument("--drift-max", default="", help="comma-separated caps: the --cell rows with each")
    ap.add_argument("--data", default=str(rd.DATA), help="the animations' folder (default: ../shared/data)")
    a = ap.parse_args()
    ladder = libsac.LADDER_STED
    rows = [{"target_sted": s, "drift_max": float("inf")} for s in ladder[::-1][:2]]
    rows += [{"target_sted": s} for s in ladder[::-1]]
    if a.no_ladder:
        rows = []
    rows += [{"target_kg": float(k)} for k in a.kg.split(",") if k]
    for cell in filter(None, a.cell.split(";")):
        sted, kg = (float(x) for x in cell.split(","))
        caps = [float(c) for c in a.drift_max.split(",") if c]
        rows += [{"target_sted": sted, "target_kg": kg, "drift_max": c} for c in caps] if caps else \
            [{"target_sted": sted, "target_kg": kg}]
        if a.cell_nocap:
            rows.append({"target_sted": sted, "target_kg": kg, "drift_max": float("inf")})
    rows = [dict(r, **KINDS[a.kind]) for r in rows]
    out = pathlib.Path(a.out)
    done = {(r["animation"], r["params"]) for r in csv.DictReader(open(out))} if out.exists() else set()
    for p in rows:
        for name in a.animations.split(","):
            ps = rd.params_str(p)
            if (name, ps) in done:
                continue
            faces, frames = rd.load_animation(name, pathlib.Path(a.data), 0)
            t0 = time.time()
            res = rd.run_one(libsac, faces, frames, p)
            res.update(animation=name, params=ps, wall=time.time() - t0, version=libsac.version())
            new = not out.exists()
            with open(out, "a", newline="") as f:
                w = csv.DictWriter(f, fieldnames=list(res.keys()))
                if new:
                    w.writeheader()
                w.writerow(res)
            print("%s %s bpvf %.4f kg %.3f sted %.4f (%.0f s)" % (name, ps, res["bpvf"], res["kg"], res["sted"],
                                                                 res["wall"]), flush=True)


if __name__ == "__main__":
    main()
