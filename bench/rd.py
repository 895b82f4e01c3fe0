"""Rate-distortion and speed of libsac against its peers, on real animations: one command.

    python3 bench/rd.py [--animations a,b,...] [--quick] [--out DIR] [--methods m,...]
                        [--frames N] [--backend cpu] [--fresh] [--plots-only]

For every animation (default: horse_collapse, pdance, pjump, chickencrossing, samba, read from
../shared/data) and every method in bench/peers (libsac and Draco, meshoptimizer, temporal PCA,
plain quantization), it sweeps the method's parameters, encodes, decodes, and measures the
decoded animation against the original with libsac's own metrics (sac.kg_error, sac.sted).
One row per run goes to DIR/rd.csv (appended as soon as the run ends; a rerun skips the rows
already there, unless --fresh) and all rows to DIR/rd.json; then DIR/rd_<animation>.png (KG
and STED against bpvf), DIR/speed.png and DIR/pareto.md. Runs are sequential (timings are
per-process wall clock on a quiet machine). See bench/README.md for the columns.
"""
import argparse
import csv
import json
import math
import os
import pathlib
import sys
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
try:
    import sac
except ImportError:  # not installed: the package beside us (python/sac), with SAC_LIBRARY set
    sys.path.insert(0, str(ROOT / "python"))
    import sac

# The harness measures every method with the library's own metrics, and only with them.
from sac import kg_error, sted  # noqa: E402

from bench import peers  # noqa: E402

DATA = ROOT.parent / "shared" / "data"
DEFAULT_ANIMATIONS = ["horse_collapse", "pdance", "pjump", "chickencrossing", "samba"]
COLUMNS = ["animation", "method", "params", "n", "t", "bytes", "bpvf", "kg", "sted", "enc_s_per_frame",
           "dec_s_per_frame", "enc_cpu_s_per_frame", "dec_cpu_s_per_frame", "version", "date", "load"]
FLOATS = ("bpvf", "kg", "sted", "enc_s_per_frame", "dec_s_per_frame", "enc_cpu_s_per_frame", "dec_cpu_s_per_frame",
          "load")
#: The quality target of the Pareto table: KG in percent, STED as sac.sted returns it.
KG_TARGET, STED_TARGET = 0.5, 0.02


def params_str(p):
    """A run's parameters as 'k=v;k=v' (sorted keys: the cache key)."""
    return ";".join("%s=%s" % (k, p[k]) for k in sorted(p))


def method_version(m):
    return m.version() if hasattr(m, "version") else getattr(m, "VERSION", "")


def run_one(m, faces, frames, params):
    """Encode, decode and measure one run; returns the row's measured fields."""
    t, n, _ = frames.shape
    load = os.getloadavg()[0]
    t0, c0 = time.perf_counter(), time.process_time()
    data = m.encode(faces, frames, **params)
    t1, c1 = time.perf_counter(), time.process_time()
    _, dec = m.decode(data)
    t2, c2 = time.perf_counter(), time.process_time()
    perm = np.asarray(m.match(faces, frames, data))
    if perm.ndim == 2:  # one matching per frame (the decoded vertex set changes over time)
        out = np.stack([np.asarray(d)[p] for d, p in zip(dec, perm)]).astype(np.float32)
    else:
        out = np.ascontiguousarray(np.asarray(dec)[:, perm], dtype=np.float32)
    if out.shape != frames.shape:
        raise ValueError("%s decoded shape %s, expected %s" % (m.NAME, out.shape, frames.shape))
    if not np.isfinite(out).all():
        raise ValueError("%s decoded non-finite positions" % m.NAME)
    return {"n": n, "t": t, "bytes": len(data), "bpvf": 8.0 * len(data) / (n * t),
            "kg": kg_error(frames, out), "sted": sted(faces, frames, out),
            "enc_s_per_frame": (t1 - t0) / t, "dec_s_per_frame": (t2 - t1) / t,
            "enc_cpu_s_per_frame": (c1 - c0) / t, "dec_cpu_s_per_frame": (c2 - c1) / t, "load": load}


def read_rows(path):
    if not path.exists():
        return []
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    for r in rows:
        for k in ("n", "t", "bytes"):
            r[k] = int(r[k])
        for k in FLOATS:
            r[k] = float(r[k]) if r.get(k) not in (None, "") else float("nan")
    if rows and list(rows[0].keys()) != COLUMNS:  # written by an older harness: rewrite with today's columns
        write_csv(path, rows)
    return rows


def key(r):
    return (r["animation"], r["method"], r["params"], int(r["t"]), r["version"])


def load_animation(name, data_dir, frames_limit):
    with np.load(data_dir / (name + ".npz")) as z:
        faces = np.ascontiguousarray(z["faces"], dtype=np.int32)
        frames = z["frames"] if not frames_limit else z["frames"][:frames_limit]
        return faces, np.ascontiguousarray(frames, dtype=np.float32)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--animations", default=",".join(DEFAULT_ANIMATIONS),
                    help="comma-separated names in the data folder (default: %(default)s); 'all' for every one")
    ap.add_argument("--methods", default=",".join(m.NAME for m in peers.ALL),
                    help="comma-separated methods (default: %(default)s)")
    ap.add_argument("--quick", action="store_true", help="a small subset of every sweep")
    ap.add_argument("--out", default=str(ROOT / "bench" / "out"), help="output folder (default: bench/out)")
    ap.add_argument("--data", default=str(DATA), help="the animations' folder (default: ../shared/data)")
    ap.add_argument("--frames", type=int, default=0, help="only the first N frames of each animation (0: all)")
    ap.add_argument("--backend", default="cpu", help="libsac's backend (default: cpu)")
    ap.add_argument("--fresh", action="store_true", help="rerun runs already in the CSV (replacing them)")
    ap.add_argument("--plots-only", action="store_true", help="only redraw the plots and table from the CSV")
    a = ap.parse_args(argv)

    out = pathlib.Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    csv_path = out / "rd.csv"
    data_dir = pathlib.Path(a.data)
    names = a.animations.split(",")
    if names == ["all"]:
        names = sorted(p.stem for p in data_dir.glob("*.npz"))
    methods = [peers.BY_NAME[m] for m in a.methods.split(",") if m]
    peers.libsac.BACKEND = a.backend
    rows = read_rows(csv_path)
    started = time.perf_counter()

    if not a.plots_only:
        if not data_dir.is_dir():
            sys.exit("rd: %s not found (the shared animations)" % data_dir)
        usable = []
        for m in methods:
            ok, why = m.available()
            if ok:
                usable.append(m)
            else:
                print("rd: skipping %s (%s)" % (m.NAME, why), flush=True)
        if a.fresh:
            drop = {(nm, m.NAME) for nm in names for m in usable}
            rows = [r for r in rows if (r["animation"], r["method"]) not in drop]
            write_csv(csv_path, rows)
        done = {key(r) for r in rows}
        for name in names:
            if not (data_dir / (name + ".npz")).exists():
                print("rd: no %s in %s, skipped" % (name, data_dir), flush=True)
                continue
            faces, frames = load_animation(name, data_dir, a.frames)
            t_anim = time.perf_counter()
            for m in usable:
                ver = method_version(m)
                for p in m.grid(a.quick):
                    row = {"animation": name, "method": m.NAME, "params": params_str(p), "t": frames.shape[0],
                           "version": ver}
                    if key(row) in done:
                        continue
                    try:
                        row.update(run_one(m, faces, frames, p))
                    except Exception as e:  # one failed run is reported, not cached, and the sweep goes on
                        print("rd: %s %s %s FAILED: %s: %s" % (name, m.NAME, row["params"], type(e).__name__, e),
                              flush=True)
                        continue
                    row["date"] = time.strftime("%Y-%m-%d %H:%M:%S")
                    rows.append(row)
                    done.add(key(row))
                    append_csv(csv_path, row)
                    print("rd: %-15s %-13s %-26s %7.3f bpvf  KG %8.4f  STED %.5f  enc %.4f  dec %.4f s/frame"
                          % (name, m.NAME, row["params"], row["bpvf"], row["kg"], row["sted"],
                             row["enc_s_per_frame"], row["dec_s_per_frame"]), flush=True)
            print("rd: %s done in %.0f s" % (name, time.perf_counter() - t_anim), flush=True)

    with open(out / "rd.json", "w") as f:
        json.dump(rows, f, indent=1)
    from bench import plots
    keep = [r for r in rows if r["animation"] in names and r["method"] in {m.NAME for m in methods}]
    labels = {m.NAME: m.LABEL for m in peers.ALL}
    order = [m.NAME for m in methods]
    pngs = plots.rd_charts(keep, out, labels, order, KG_TARGET, STED_TARGET)
    pngs.append(plots.speed_chart(keep, out / "speed.png", labels, order))
    table = plots.pareto_table(keep, order, names, KG_TARGET, STED_TARGET)
    if any(r["method"] == "sac" for r in keep):
        table += "\n" + plots.ladder_table(keep, names, "sac")
    (out / "pareto.md").write_text(table)
    print(table)
    print("rd: wrote %s, %s, %s and %s (%.0f s)" % (csv_path, out / "rd.json", out / "pareto.md",
                                                  ", ".join(p.name for p in pngs), time.perf_counter() - started))


def write_csv(path, rows):
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, COLUMNS)
        w.writeheader()
        for r in rows:
            w.writerow({k: fmt(r.get(k)) for k in COLUMNS})


def append_csv(path, row):
    new = not path.exists() or path.stat().st_size == 0
    with open(path, "a", newline="") as f:
        w = csv.DictWriter(f, COLUMNS)
        if new:
            w.writeheader()
        w.writerow({k: fmt(row.get(k)) for k in COLUMNS})


def fmt(v):
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else str(v)
    return v


if __name__ == "__main__":
    main()
