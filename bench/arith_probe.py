"""Rate and decoding speed of the predictive mode for one or several builds of libsac, on the
first frames of the shared animations: the probe of the cheaper arithmetic of format 2.0.

    SAC_LIBRARY=build/libsac/libsac.so python3 bench/arith_probe.py [--clips a,b] [--frames 48]
        [--target | --step 0.02] [--reps 3]
    python3 bench/arith_probe.py --libs base=/path/libsac.so,horn=/path/libsac.so [...]

Per clip: the default encoder (reorder=True, the order-free rate) at STED 0.02 and KG 0.5 %
(--target, rate control: slow) or at one grid step (--step, in mean edge lengths: screening);
bpvf, STED and KG in the input's vertex order (the encoder's vertex map undone), the decoder's
output checked against the encoder's reconstruction, and the decoder's ms/frame on one thread
(sac.decode of the whole stream, the process's CPU time, best of --reps). With --libs each
build runs in child processes of its own (SAC_LIBRARY set) and, clip by clip, the timing
rounds alternate between the builds, so that the ratios come from one run of a shared, noisy
machine; the last columns are each build's bpvf and speed over the first build's. --cache DIR
keeps each build's streams and rows, and reuses them while the library file and the options
are the same (the timing always runs again).
"""
import argparse
import json
import os
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
CLIPS = "pdance,pjump,samba,chickencrossing,horse_collapse"


def encode_clip(name, frames_max, step, streams):
    """Encodes one clip with the library this process loaded; returns its row (a dict)."""
    import sac
    d = np.load(DATA / (name + ".npz"))
    faces, frames = d["faces"], d["frames"][:frames_max]
    t, n, _ = frames.shape
    opts = dict(step=step) if step else dict(target_sted=0.02, target_kg=0.5)
    t0 = time.perf_counter()
    r = sac.encode_with_details(faces, frames, reorder=True, backend="cpu", **opts)
    enc = time.perf_counter() - t0
    _, dec = sac.decode(r.data, backend="cpu")
    if not np.array_equal(dec, r.reconstruction):
        raise SystemExit("%s: the decoder's output differs from the encoder's reconstruction" % name)
    rec = r.reconstruction[:, r.stats["vertex_map"]]  # the input's vertex order
    path = pathlib.Path(streams) / (name + ".sac")
    path.write_bytes(r.data)
    return dict(clip=name, frames=t, verts=n, bpvf=len(r.data) * 8 / (t * n), sted=sac.sted(faces, frames, rec),
                kg=sac.kg_error(frames, rec), step=r.stats["step"], gop=sac.info(r.data)["gop"], enc_s=enc,
                stream=str(path))


def decode_ms(path, reps):
    """Best of reps: CPU ms per frame of sac.decode on one thread (the library this process loaded):
    the process's CPU time, not the wall clock, so that other work on a shared machine counts less."""
    import sac
    data = pathlib.Path(path).read_bytes()
    best = float("inf")
    for _ in range(reps):
        t0 = time.process_time()
        _, fr = sac.decode(data, backend="cpu")
        best = min(best, (time.process_time() - t0) * 1e3 / fr.shape[0])
    return best


def child(args):
    if args.child == "encode":
        rows = [encode_clip(c, args.frames, args.step, args.streams) for c in args.clips.split(",")]
        print(json.dumps(rows))
    else:
        print(json.dumps(decode_ms(args.child_stream, args.reps)))


def run_child(lib, argv):
    env = dict(os.environ, SAC_LIBRARY=lib, PYTHONPATH=str(ROOT / "python"), OMP_NUM_THREADS="1")
    out = subprocess.run([sys.executable, __file__] + argv, env=env, capture_output=True, text=True)
    if out.returncode:
        raise SystemExit("%s (SAC_LIBRARY=%s) failed:\n%s" % (" ".join(argv), lib, out.stderr[-3000:]))
    return json.loads(out.stdout.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clips", default=CLIPS)
    ap.add_argument("--frames", type=int, default=48, help="the first this many frames of each clip (default 48)")
    g = ap.add_mutually_exclusive_group()
    g.add_argument("--target", action="store_true", help="rate control at STED 0.02, KG 0.5 %% (the default)")
    g.add_argument("--step", type=float, default=0.0, help="one fixed grid step instead (screening)")
    ap.add_argument("--reps", type=int, default=3, help="decoding timing rounds (best of; default 3)")
    ap.add_argument("--libs", default=None, help="NAME=PATH,...: builds to compare (default: $SAC_LIBRARY as 'lib')")
    ap.add_argument("--jobs", type=int, default=1, help="builds encoding at once (default 1)")
    ap.add_argument("--json", default=None, help="also write the rows here")
    ap.add_argument("--cache", default=None,
                    help="keep each build's streams and rows in DIR/NAME and reuse them when the clips, frames, "
                         "step and library file match (the timing is always run again)")
    ap.add_argument("--child", choices=("encode", "time"), help=argparse.SUPPRESS)
    ap.add_argument("--streams", help=argparse.SUPPRESS)
    ap.add_argument("--child-stream", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        return child(a)
    if a.libs:
        libs = [tuple(x.split("=", 1)) for x in a.libs.split(",")]
    else:
        lib = os.environ.get("SAC_LIBRARY")
        if not lib:
            raise SystemExit("set SAC_LIBRARY or give --libs")
        libs = [("lib", lib)]
    if not DATA.is_dir():
        raise SystemExit("the shared animations are not at %s" % DATA)
    for name, path in libs:
        if not pathlib.Path(path).exists():
            raise SystemExit("%s: no library at %s" % (name, path))
    tmp = a.cache or tempfile.mkdtemp(prefix="arith_probe_")
    base = ["--clips", a.clips, "--frames", str(a.frames), "--step", str(a.step)]

    def enc(item):
        name, path = item
        d = pathlib.Path(tmp) / name
        d.mkdir(parents=True, exist_ok=True)
        st = pathlib.Path(path).resolve().stat()
        key = dict(args=base, lib=str(pathlib.Path(path).resolve()), size=st.st_size, mtime=st.st_mtime)
        cached = d / "rows.json"
        if a.cache and cached.exists():
            old = json.loads(cached.read_text())
            if old["key"] == key:
                return name, old["rows"]
        out = run_child(path, base + ["--child", "encode", "--streams", str(d)])
        cached.write_text(json.dumps(dict(key=key, rows=out)))
        for row in out:  # progress, before the timing rounds
            print("encoded %s %s: bpvf %.4f STED %.4f KG %.3f step %.4f, %.0f s" % (
                name, row["clip"], row["bpvf"], row["sted"], row["kg"], row["step"], row["enc_s"]),
                file=sys.stderr, flush=True)
        return name, out

    import concurrent.futures
    with concurrent.futures.ThreadPoolExecutor(max(1, a.jobs)) as ex:
        rows = dict(ex.map(enc, libs))
    if a.json:
        pathlib.Path(a.json).write_text(json.dumps(rows, indent=1))
    # timing: per clip, rounds alternate between the builds (one decode per child per round)
    for i in range(len(rows[libs[0][0]])):
        for r in range(a.reps):
            for name, path in libs:
                row = rows[name][i]
                ms = run_child(path, ["--child", "time", "--child-stream", row["stream"], "--reps", "1"])
                row["dec_ms"] = min(row.get("dec_ms", float("inf")), ms)
    what = ("step %g" % a.step) if a.step else "STED 0.02, KG 0.5 %"
    print("%d frames, reorder=True, %s; decode: CPU ms/frame, 1 thread, best of %d" % (a.frames, what, a.reps))
    print("| build | clip | bpvf | STED | KG %% | step | enc s | dec ms/f | bpvf / %s | speed-up |" % libs[0][0])
    print("|---|---|---|---|---|---|---|---|---|---|")
    ref = {row["clip"]: row for row in rows[libs[0][0]]}
    for name, _ in libs:
        for row in rows[name]:
            b = ref[row["clip"]]
            print("| %s | %s | %.4f | %.4f | %.3f | %.4f | %.0f | %.2f | %.4f | %.2f |"
                  % (name, row["clip"], row["bpvf"], row["sted"], row["kg"], row["step"], row["enc_s"], row["dec_ms"],
                     row["bpvf"] / b["bpvf"], b["dec_ms"] / row["dec_ms"]))
    if a.json:
        pathlib.Path(a.json).write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()
