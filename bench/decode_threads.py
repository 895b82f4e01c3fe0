"""Decode time per frame of libsac's default mode on 1 and more threads, and against another
build of libsac (e.g. the one before the decoder took threads), in one run.

    python3 bench/decode_threads.py [--clips pdance,pjump] [--frames 48] [--threads 1,2]
                                    [--repeat 5] [--compare TREE] [--cache DIR]

For every clip it times a player's loop (sac.Decoder created, then next_frame into one reused
(n, 3) buffer, the decoder's creation included) and Decoder.decode_range over all frames, on
each thread count, the best of --repeat runs, as wall-clock and process CPU milliseconds per
frame, and the pool share: the part of the CPU time that ran on threads other than the
caller's (Linux; on a machine with cores to spare, 2 threads take at least max(share, 1 - share)
of the 1-thread time). --compare TREE times the same loop with another source tree's binding and library
(TREE/python, TREE/build/libsac/libsac.so) in a child process, alternating with this one's
runs, so that both see the same load on a shared machine (compare ratios, not times, between
runs). The streams are bench/decode_speed.py's cached ones (the shared animations at
STED 0.02, KG 0.5 %, order-free), read from its cache (--cache, default
~/.cache/libsac-bench/decode_speed); a clip without a cached stream is encoded here at the
default step (0.02 mean edge lengths, order-free) and says so.
"""
import argparse
import inspect
import json
import os
import pathlib
import sys
import threading
import time

import numpy as np

from threads_common import compare_child, thread_cpu

ROOT = pathlib.Path(__file__).resolve().parents[1]


def stream(name, frames, cache):
    """(stream bytes, how it was made) for the clip's first `frames` frames."""
    for p in sorted(pathlib.Path(cache).glob("%s-%df-sac*.npz" % (name, frames))):
        with np.load(p) as z:
            return bytes(z["data"]), "decode_speed's cached stream at the target (%s)" % p.name
    import sac
    with np.load(ROOT.parent / "shared" / "data" / (name + ".npz")) as z:
        faces, x = z["faces"], z["frames"][:frames]
    return sac.encode(faces, np.ascontiguousarray(x, dtype=np.float32), reorder=True, backend="cpu"), "encoded here at step 0.02"


def time_once(data, threads, how):
    """(wall ms, CPU ms, share) per frame of one decode of every frame, `how` = loop or range;
    share: the part of the CPU time spent on threads other than this one (the pool's)."""
    import sac
    kw = {"threads": threads} if "threads" in inspect.signature(sac.Decoder).parameters else {}
    if threads != 1 and not kw:
        return None
    me = str(threading.get_native_id())
    cpu0 = thread_cpu()
    w0, c0 = time.perf_counter(), time.process_time()
    dec = sac.Decoder(data, backend="cpu", **kw)
    if how == "range":
        dec.decode_range(0, dec.nframes)
    else:
        buf = np.empty((dec.nverts, 3), np.float32)
        for _ in range(dec.nframes):
            dec.next_frame(buf)
    t = dec.nframes
    wall, cpu = 1e3 * (time.perf_counter() - w0) / t, 1e3 * (time.process_time() - c0) / t
    cpu1 = thread_cpu()
    dec.close()
    total = sum(cpu1[k] - cpu0.get(k, 0.0) for k in cpu1)
    others = sum(cpu1[k] - cpu0.get(k, 0.0) for k in cpu1 if k != me)
    return wall, cpu, (others / total if total > 0 else 0.0)


def child():
    """--child: reads one JSON job per line ({"data": path, "threads": k, "how": ...}), answers times."""
    for line in sys.stdin:
        job = json.loads(line)
        out = time_once(pathlib.Path(job["data"]).read_bytes(), job["threads"], job["how"])
        print(json.dumps(out), flush=True)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--clips", default="pdance,pjump")
    ap.add_argument("--frames", type=int, default=48)
    ap.add_argument("--threads", default="1,2")
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--compare", default="", help="another source tree, built (its python/ and build/libsac/libsac.so)")
    ap.add_argument("--cache", default=os.path.join(os.path.expanduser("~"), ".cache", "libsac-bench", "decode_speed"))
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child:
        return child()
    sys.path.insert(0, str(ROOT / "python"))
    threads = [int(x) for x in a.threads.split(",")]
    other = compare_child(__file__, a.compare)
    tmp = pathlib.Path(os.environ.get("TMPDIR", "/tmp")) / "sac-decode-threads"
    tmp.mkdir(exist_ok=True)
    print("| clip | vertices | build | call | " + " | ".join("%d thread%s ms/frame (CPU) [pool share]" % (k, "s" if k > 1 else "")
                                                        for k in threads) + " | 1 / %d |" % threads[-1])
    print("|---|---|---|---|" + "---|" * (len(threads) + 1))
    for name in a.clips.split(","):
        data, made = stream(name, a.frames, a.cache)
        path = tmp / (name + ".sac")
        path.write_bytes(data)
        import sac
        n = sac.info(data)["nverts"]
        best = {}
        for _ in range(a.repeat):
            for how in ("loop", "range"):
                for k in threads:
                    r = time_once(data, k, how) if how == "loop" or hasattr(sac.Decoder, "decode_range") else None
                    if r:
                        best[("this", how, k)] = min(best.get(("this", how, k), r), r)
                    if other and how == "loop":
                        other.stdin.write(json.dumps({"data": str(path), "threads": k, "how": how}) + "\n")
                        other.stdin.flush()
                        r = json.loads(other.stdout.readline())
                        if r:
                            best[("other", how, k)] = min(best.get(("other", how, k), tuple(r)), tuple(r))
        for build in ("this", "other"):
            for how in ("loop", "range"):
                cells = [best.get((build, how, k)) for k in threads]
                if not any(cells):
                    continue
                ratio = "%.2f" % (cells[0][0] / cells[-1][0]) if cells[0] and cells[-1] else "n/a"
                print("| %s | %d | %s | %s | %s | %s |" % (
                    name, n, "this tree" if build == "this" else a.compare, "player loop" if how == "loop" else "decode_range",
                    " | ".join("%.1f (%.1f) [%.0f %%]" % (c[0], c[1], 100 * c[2]) if c else "n/a" for c in cells), ratio))
        print("(%s: %s)" % (name, made))
    if other:
        other.stdin.close()
        other.wait()


if __name__ == "__main__":
    main()
