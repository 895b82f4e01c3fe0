"""Per-step time per frame of the C path and the OpenCL path, measured in one run, as ratios.

    python3 bench/stages.py [--reps N] [--device NAME] [--dense-exe PATH] [--json OUT]

Meshes: static_lucy100k (50k vertices, 100k triangles) deformed smoothly (a twist about its
long axis plus a bend), frame 0 -> the deformed copy; and pjump (the paper's Jump), frame
0 -> 1. Steps, one frame each:
  gradient, polar, log, exp   the public stage API (sac.deformation_gradients, ...) on a "cpu"
                              context and on an OpenCL context (double and float);
  reconstruct, encode 3a-3c   the internal launchers (the dense l x m reconstruction at l = 100,
                              and the encoder's fused frame: gradients -> fields -> descriptors
                              with J and the fields resident on the device) timed by
                              bench/stages_dense.c, which this script builds against the
                              build's libsac_internal.a (next to the libsac the package loaded)
                              unless --dense-exe names a built one.
Each time is the median of --reps calls after one warm-up call (the warm-up builds the
kernels); the C and OpenCL calls of a step alternate, so changing machine load hits both.
OpenCL times include the host-side staging and the transfers: they are what the launcher
costs a caller that holds host arrays. ratio = C time / OpenCL time (> 1: OpenCL
is faster). Shared data: ../shared/data next to the repository.
"""
import argparse
import json
import os
import pathlib
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

import sac
from sac import _native

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
BASES = 100


def lucy_deformed():
    d = np.load(DATA / "static_lucy100k.npz")
    faces, x = d["faces"], d["frames"][0].astype(np.float64)
    lo, hi = x.min(0), x.max(0)
    axis = int(np.argmax(hi - lo))
    u = (x[:, axis] - lo[axis]) / (hi[axis] - lo[axis])  # 0..1 along the long axis
    o = [k for k in range(3) if k != axis]
    c = 0.5 * (lo + hi)
    y = x.copy()
    th = 0.6 * u  # twist: up to 0.6 rad at the top
    p, q = x[:, o[0]] - c[o[0]], x[:, o[1]] - c[o[1]]
    y[:, o[0]] = c[o[0]] + np.cos(th) * p - np.sin(th) * q
    y[:, o[1]] = c[o[1]] + np.sin(th) * p + np.cos(th) * q
    y[:, o[0]] += 0.15 * (hi[axis] - lo[axis]) * u ** 2  # bend
    return faces, x, y


def pjump():
    d = np.load(DATA / "pjump.npz")
    return d["faces"], d["frames"][0].astype(np.float64), d["frames"][1].astype(np.float64)


def timed(fns, reps):
    """{name: median seconds} of the calls in fns, interleaved (one of each per round), so a
    machine whose load changes during the run slows every path alike; one warm-up round
    first (it builds the kernels)."""
    for fn in fns.values():
        fn()
    ts = {k: [] for k in fns}
    for _ in range(reps):
        for k, fn in fns.items():
            t = time.perf_counter()
            fn()
            ts[k].append(time.perf_counter() - t)
    return {k: statistics.median(v) for k, v in ts.items()}


def public_steps(faces, src, dst, ctx_c, ctx_cl, reps):
    """{step: {"c": s, "cl_double": s, "cl_float": s}} for the public stage API."""
    J = sac.deformation_gradients(faces, src, dst, context=ctx_c)
    U, _ = sac.polar_decompose(J, context=ctx_c)
    a = sac.rotation_log(U, context=ctx_c)
    calls = {
        "gradient": lambda ctx, p: sac.deformation_gradients(faces, src, dst, precision=p, context=ctx),
        "polar": lambda ctx, p: sac.polar_decompose(J, precision=p, context=ctx),
        "log": lambda ctx, p: sac.rotation_log(U, precision=p, context=ctx),
        "exp": lambda ctx, p: sac.rotation_exp(a, precision=p, context=ctx),
    }
    out = {}
    for step, call in calls.items():
        fns = {"c": lambda: call(ctx_c, "double")}
        if ctx_cl is not None:
            fns["cl_double"] = lambda: call(ctx_cl, "double")
            fns["cl_float"] = lambda: call(ctx_cl, "float")
        out[step] = timed(fns, reps)
    return out


def dense_exe(given):
    """The stages_dense helper: --dense-exe, else built here against libsac_internal.a."""
    if given:
        return given
    libdir = pathlib.Path(_native.library_path).resolve().parent
    archive = libdir / "libsac_internal.a"
    cc = shutil.which(os.environ.get("CC", "cc"))
    if not archive.exists() or not cc:
        print("bench: no %s or no C compiler: the encode 3a-3c and reconstruct rows are left out" % archive,
              file=sys.stderr)
        return None
    exe = pathlib.Path(tempfile.mkdtemp(prefix="sac_bench_")) / "stages_dense"
    cmd = [cc, "-std=c99", "-O2", "-D_POSIX_C_SOURCE=200809L", "-DSAC_HAVE_OPENCL=1", "-DCL_TARGET_OPENCL_VERSION=120",
           "-I%s" % (ROOT / "libsac/include"), "-I%s" % (ROOT / "libsac/src"), str(ROOT / "bench/stages_dense.c"),
           str(archive), "-lOpenCL", "-lcholmod", "-larpack", "-lopenblas", "-lm", "-lpthread", "-o", str(exe)]
    r = subprocess.run(cmd, capture_output=True, text=True)
    if r.returncode != 0:
        print("bench: building stages_dense failed:\n%s" % r.stderr, file=sys.stderr)
        return None
    return str(exe)


def dense_steps(exe, faces, src, dst, reps, device):
    with tempfile.NamedTemporaryFile(suffix=".bin", delete=False) as f:
        f.write(np.array([len(src), len(faces)], dtype=np.uint64).tobytes())
        f.write(np.ascontiguousarray(faces, dtype=np.uint32).tobytes())
        f.write(np.ascontiguousarray(src, dtype=np.float64).tobytes())
        f.write(np.ascontiguousarray(dst, dtype=np.float64).tobytes())
        path = f.name
    env = dict(os.environ)
    if device:
        env["SAC_BENCH_DEVICE"] = device
    try:
        r = subprocess.run([exe, path, str(BASES), str(reps)], capture_output=True, text=True, env=env)
    finally:
        os.unlink(path)
    if r.returncode != 0:
        print("bench: stages_dense failed (%d): %s" % (r.returncode, r.stderr), file=sys.stderr)
        return {}
    d = json.loads(r.stdout)
    names = {"reconstruct": "reconstruct", "encode_frame": "encode 3a-3c"}
    return {names[k]: v for k, v in d["steps"].items()}


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--device", default=None, help="OpenCL device name filter (default: libsac's choice)")
    ap.add_argument("--dense-exe", default=None, help="a built bench/stages_dense (else built here)")
    ap.add_argument("--json", default=None, help="also write the numbers to this file")
    a = ap.parse_args()
    if not DATA.is_dir():
        sys.exit("bench: %s not found (the shared data)" % DATA)
    ctx_c = sac.Context("cpu")
    try:
        ctx_cl = sac.Context("opencl:" + a.device if a.device else "opencl")
    except sac.errors.SacError as exc:  # no device: the C column alone
        print("bench: no OpenCL device (%s): C times only" % exc, file=sys.stderr)
        ctx_cl = None
    exe = dense_exe(a.dense_exe) if ctx_cl is not None else None
    device = ctx_cl.backend if ctx_cl is not None else "none"
    print("device: %s; %s; reps %d; l = %d" % (device, time.strftime("%Y-%m-%d %H:%M"), a.reps, BASES))
    print()
    print("| mesh | m | step | C ms | OpenCL double ms | C / CL double | OpenCL float ms | C / CL float |")
    print("|---|---|---|---|---|---|---|---|")
    results = {"device": device, "reps": a.reps, "l": BASES, "meshes": {}}
    for name, load in (("lucy50k deformed", lucy_deformed), ("pjump 0->1", pjump)):
        faces, src, dst = load()
        steps = public_steps(faces, src, dst, ctx_c, ctx_cl, a.reps)
        if exe:
            steps.update(dense_steps(exe, faces, src, dst, a.reps, a.device))
        results["meshes"][name] = {"m": len(faces), "n": len(src), "steps": steps}
        for step in ("gradient", "polar", "log", "encode 3a-3c", "reconstruct", "exp"):
            if step not in steps:
                continue
            t = steps[step]
            cells = ["%.2f" % (1e3 * t["c"])]
            for p in ("cl_double", "cl_float"):
                if p in t:
                    cells += ["%.2f" % (1e3 * t[p]), "%.2f" % (t["c"] / t[p])]
                else:
                    cells += ["-", "-"]
            print("| %s | %d | %s | %s |" % (name, len(faces), step, " | ".join(cells)))
    if a.json:
        pathlib.Path(a.json).write_text(json.dumps(results, indent=1))


if __name__ == "__main__":
    main()
