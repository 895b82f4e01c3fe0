"""Encode time of libsac's default mode at the target on 1 and more threads, and against another
build of libsac (e.g. the one before the encoder took threads), in one run.

    python3 bench/encode_threads.py [--clips cloth,pdance,horse_collapse] [--frames 48]
                                    [--threads 1,2] [--repeat 3] [--backend cpu] [--compare TREE] [--kept]

Every clip (cloth: the bundled sample, the others from ../shared/data) is encoded, its first
--frames frames, at the target (sac.encode(..., target_sted=0.02, target_kg=0.5,
reorder=True; --kept: the input's order kept, reorder=False), on a context of --backend: "cpu", or "auto", OpenCL where present) on each
thread count, the thread counts alternating within each of --repeat rounds so that all see
the same load on a shared machine; the table gives
the best round's wall-clock and process CPU seconds, the pool share (the part of the CPU time
on threads other than the caller's, Linux) and the speed-up against the first thread count.
Every thread count must write the same bytes (the script stops otherwise). --compare TREE
times the same encode with another source tree's binding and library (TREE/python,
TREE/build/libsac/libsac.so) in a child process, in the same rounds, on its first thread
count (a build without the encoder's threads runs one whatever the context says), and
checks that its stream is this tree's.
"""
import argparse
import hashlib
import json
import pathlib
import sys
import threading
import time

import numpy as np

from threads_common import compare_child, thread_cpu

ROOT = pathlib.Path(__file__).resolve().parents[1]


def clip(name, frames):
    """(faces, frames float32) of the clip's first `frames` frames, or None where it is absent."""
    path = ROOT / "python" / "sac" / "data" / "cloth_vellum_drape.npz" if name == "cloth" else \
        ROOT.parent / "shared" / "data" / (name + ".npz")
    if not path.exists():
        return None
    with np.load(path, allow_pickle=True) as z:
        return np.asarray(z["faces"]), np.ascontiguousarray(z["frames"][:frames], dtype=np.float32)


def time_once(name, frames, threads, backend, reorder=True):
    """(wall s, CPU s, pool share, sha1 of the stream, bytes, passes) of one encode at the target."""
    import sac
    faces, x = clip(name, frames)
    try:
        ctx = sac.Context(backend, threads=threads)
    except TypeError:  # a build before contexts had threads (libsac 0.10.0): one thread
        ctx = sac.Context(backend)
    me = str(threading.get_native_id())
    cpu0 = thread_cpu()
    w0, c0 = time.perf_counter(), time.process_time()
    r = sac.encode_with_details(faces, x, target_sted=0.02, target_kg=0.5, reorder=reorder, context=ctx)
    wall, cpu = time.perf_counter() - w0, time.process_time() - c0
    cpu1 = thread_cpu()
    total = sum(cpu1[k] - cpu0.get(k, 0.0) for k in cpu1)
    others = sum(cpu1[k] - cpu0.get(k, 0.0) for k in cpu1 if k != me)
    return (wall, cpu, others / total if total > 0 else 0.0, hashlib.sha1(r.data).hexdigest(), len(r.data),
            int(r.stats.get("rate_iterations", 0)))


def child():
    """--child: reads one JSON job per line ({"clip", "frames", "threads", "backend", "reorder"}), answers time_once's tuple."""
    for line in sys.stdin:
        job = json.loads(line)
        print(json.dumps(time_once(job["clip"], job["frames"], job["threads"], job["backend"], job.get("reorder", True))),
              flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--clips", default="cloth,pdance,horse_collapse")
    ap.add_argument("--frames", type=int, default=48)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--backend", default="cpu", help='the contexts\' backend: "cpu" (default), "auto", "opencl"')
    ap.add_argument("--compare", default="", help="another source tree, built (its python/ and build/libsac/libsac.so)")
    ap.add_argument("--kept", action="store_true", help="keep the input's vertex order (reorder=False)")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        return child()
    sys.path.insert(0, str(ROOT / "python"))
    threads = [int(x) for x in a.threads.split(",")]
    other = compare_child(__file__, a.compare)
    print("| clip | vertices | frames | build | " +
          " | ".join("%d thread%s: wall s (CPU s) [pool share]" % (k, "s" if k > 1 else "") for k in threads) +
          " | speed-up 1 -> %d | bytes | passes |" % threads[-1])
    print("|---|---|---|---|" + "---|" * (len(threads) + 3))
    for name in a.clips.split(","):
        c = clip(name, a.frames)
        if c is None:
            print("(%s: not found, skipped)" % name)
            continue
        n, t = c[1].shape[1], c[1].shape[0]
        best, digest = {}, set()
        for _ in range(a.repeat):
            for k in threads:
                r = time_once(name, a.frames, k, a.backend, not a.kept)
                digest.add(r[3])
                if ("this", k) not in best or r[0] < best[("this", k)][0]:
                    best[("this", k)] = r
            if other:
                other.stdin.write(json.dumps({"clip": name, "frames": a.frames, "threads": threads[0], "backend": a.backend,
                                              "reorder": not a.kept}) + "\n")
                other.stdin.flush()
                r = tuple(json.loads(other.stdout.readline()))
                if ("other", threads[0]) not in best or r[0] < best[("other", threads[0])][0]:
                    best[("other", threads[0])] = r
        if len(digest) != 1:
            sys.exit("%s: the thread counts wrote different streams" % name)
        for build in ("this", "other"):
            cells = [best.get((build, k)) for k in threads]
            if not any(cells):
                continue
            ref = best[("this", threads[0])]
            speed = "%.2f" % (cells[0][0] / cells[-1][0]) if cells[0] and cells[-1] else \
                "this tree's %d threads: %.2f" % (threads[-1], cells[0][0] / best[("this", threads[-1])][0])
            same = "" if build == "this" or cells[0][3] == ref[3] else " (another stream)"
            first = next(x for x in cells if x)
            print("| %s | %d | %d | %s | %s | %s | %d%s | %d |" % (
                name, n, t, "this tree" if build == "this" else a.compare,
                " | ".join("%.2f (%.2f) [%.0f %%]" % (x[0], x[1], 100 * x[2]) if x else "-" for x in cells),
                speed, first[4], same, first[5]))
    if other:
        other.stdin.close()
        other.wait()


if __name__ == "__main__":
    main()
