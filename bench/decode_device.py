"""The predictive decoder's pass 2 on each OpenCL device against the C path: drift over a long
animation, and decode time, in one run.

    python3 bench/decode_device.py [--clip chickencrossing] [--frames 1000] [--threads 1,0]

The clip (../shared/data/NAME.npz; the bundled sample where ../shared is absent) is played
forward and back until it has --frames frames, encoded once on the C path at the target
(STED 0.02, KG 0.5 %; --step S: at that step instead), then decoded on "cpu" and on every "opencl:" backend (pass 2 on the device) with each
thread count (0: all cores). Prints, per backend: the largest difference from the C path's
frames over all frames and at the last one, whether every frame has the same bits, whether
they are the encoder's reconstruction, and the decode time per frame (wall clock, best of
--repeat). A closed-loop codec drifts from frame to frame where one backend rounds
differently; a difference of 0 over the whole clip shows that none does.
"""
import argparse
import pathlib
import time

import numpy as np

import sac

ROOT = pathlib.Path(__file__).resolve().parents[1]


def load(name, nframes):
    path = ROOT.parent / "shared" / "data" / (name + ".npz")
    if not path.exists():
        path, name = ROOT / "python" / "sac" / "data" / "cloth_vellum_drape.npz", "cloth_vellum_drape (bundled)"
    with np.load(path) as z:
        faces, clip = z["faces"], z["frames"]
    order = np.concatenate([np.arange(len(clip)), np.arange(len(clip) - 2, 0, -1)])  # forward, then back
    idx = np.resize(order, nframes)
    return name, faces, np.ascontiguousarray(clip[idx], dtype=np.float32)


def decode(data, backend, threads, repeat):
    best, out, where = None, None, ""
    with sac.Context(backend=backend, threads=threads) as ctx:
        for _ in range(repeat):
            dec = sac.Decoder(data, context=ctx)
            where = dec.backend
            t0 = time.perf_counter()
            out = dec.decode_range(0, dec.nframes)
            dt = time.perf_counter() - t0
            dec.close()
            best = dt if best is None else min(best, dt)
    return where, out, best


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--clip", default="chickencrossing")
    ap.add_argument("--frames", type=int, default=1000)
    ap.add_argument("--threads", default="1,0", help="thread counts, comma-separated (0: all cores)")
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--step", type=float, default=0.0, help="encode at this step (default: at the target)")
    a = ap.parse_args()
    name, faces, frames = load(a.clip, a.frames)
    t0 = time.perf_counter()
    opts = {"step": a.step} if a.step else {"target_sted": 0.02, "target_kg": 0.5}
    res = sac.encode_with_details(faces, frames, backend="cpu", **opts)
    print("%s: %d frames, %d vertices, encoded in %.0f s, %.4f bpvf" % (
        name, len(frames), frames.shape[1], time.perf_counter() - t0, 8 * len(res.data) / frames.shape[0] / frames.shape[1]))
    backends = ["cpu"] + [b for b in sac.backends() if b.startswith("opencl:")]
    ref = None
    extent = float(np.abs(frames).max())
    for th in [int(x) for x in a.threads.split(",")]:
        for b in backends:
            where, out, sec = decode(res.data, b, th, a.repeat)
            if ref is None:
                ref = out
            diff = np.abs(out.astype(np.float64) - ref).max(axis=(1, 2))
            print("  %-44s threads %-2s %7.2f ms/frame  max diff %.3g (last frame %.3g, relative %.3g)  same bits: %s  "
                  "= reconstruction: %s" % (where[:44], th or "all", 1000 * sec / len(frames), diff.max(), diff[-1],
                                            diff.max() / extent, out.tobytes() == ref.tobytes(),
                                            np.array_equal(out, res.reconstruction)), flush=True)


if __name__ == "__main__":
    main()
