"""The `sac` command line (also `python3 -m sac`).

    sac encode IN OUT.sac [--bases 100 --bits 18 ...]
    sac decode IN.sac OUT
    sac info IN.sac
    sac eval ORIG DECODED
    sac demo [IN]            encode + decode the bundled sample (or IN) and print the figures
    sac render ORIG OUT_DIR  PNGs: the original beside the decoded animation, error as colour
    sac plot RD.csv OUT.png  rate-distortion curves from the harness's CSV (bench/rd.py)
    sac batch IN_DIR OUT_DIR compress every clip of a folder in parallel with Dask
"""
import argparse
import os
import pathlib
import sys
import time

import numpy as np

from . import cli_tools as _cli_tools
from .errors import SacError as _SacError  # every libsac error ends the command cleanly
from .progress import Progress as _Progress  # a tqdm bar when installed, else a stderr line

SAMPLE = pathlib.Path(__file__).resolve().parent / "data" / "cloth_vellum_drape.npz"


def _write_bytes(path, data, force):
    """Atomic write that never replaces an existing file unless force: sac.io's temporary
    file in the same folder (fsynced), then a hard link, which fails rather than clobber a
    file that appeared meanwhile (with force: a rename); the temporary file never stays."""
    from .io import _atomic_write
    path = os.fspath(path)
    if os.path.lexists(path) and not force:
        raise FileExistsError("%s exists (use --force to overwrite)" % path)
    _atomic_write(path, lambda fh: fh.write(data), force)


def _encode_args(p):
    # every option defaults to None: unset, the library's own default (sac_encode_options_init)
    p.add_argument("--mode", default="predictive", choices=["predictive", "paper"],
                   help="predictive (default: every frame on one grid, predicted from its decoded neighbourhood) "
                        "or paper (the method of the paper, faithfully)")
    p.add_argument("--iframe-period", type=int, default=None, help="a random-access frame every K frames (default: frame 0 only)")
    p.add_argument("--reorder", action="store_true",
                   help="renumber vertices and reorder faces into a traversal order: cheaper connectivity; the "
                        "decoded mesh then has that order")
    p.add_argument("--reorder-faces", action="store_true",
                   help="predictive: keep the vertex order, reorder only the faces into the traversal coder's order")
    g = p.add_argument_group("predictive mode")
    g.add_argument("--step", type=float, default=None, help="grid step in mean edge lengths (default 0.02)")
    g.add_argument("--target-kg", type=float, default=None, help="search the step that meets this KG error (%%; with --target-sted: both)")
    g.add_argument("--target-sted", type=float, default=None, help="search the step that meets this STED")
    g.add_argument("--target-bpvf", type=float, default=None, help="search the step that meets this rate")
    g.add_argument("--gop", type=int, default=None,
                   help="frames per group; those between are B-frames (default: the encoder chooses; 1: P-frames only)")
    g.add_argument("--fits", type=int, default=None, help="local fits tried per frame, 1..4 (default 4; 1: rigid only, fastest)")
    g.add_argument("--drift-max", type=float, default=None,
                   help="how far (steps) the encoder may follow its neighbours' shared error (default: the encoder's "
                        "choice, 3, and with both error targets also none and 1.5; inf: no cap)")
    g.add_argument("--mixed-refs", type=int, default=None,
                   help="past anchors a frame may mix into its prediction, 0..16 (default 8; 0: none)")
    g.add_argument("--no-component-links", dest="component_links", action="store_false", default=None,
                   help="predict each component's first vertices from its own surface alone")
    g.add_argument("--vertex-steps", choices=["auto", "on", "off"], default="auto",
                   help="scale each vertex's step by its edge lengths in frame 0 (on), uniform (off), or the "
                        "encoder's choice (auto)")
    g.add_argument("--no-temporal-filter", dest="temporal_filter", action="store_false", default=None,
                   help="do not post-filter the output toward each group's other frames")
    g.add_argument("--decode-speed", type=int, default=None, choices=range(5),
                   help="decode speed against bits, 0 (fewest bits) .. 4 (fastest decode, most bits); default 1")
    g = p.add_argument_group("paper mode")
    g.add_argument("--bases", type=int, default=None, help="manifold harmonic bases l (default 100)")
    g.add_argument("--bits", type=int, default=None, help="descriptor quantization bits (default 18)")
    g.add_argument("--frame0-bits", type=int, default=None, help="I-frame position bits (default 16)")
    g.add_argument("--no-polar", dest="polar", action="store_false", default=None,
                   help="code J directly (the paper's Fig 5 ablation)")
    g.add_argument("--no-entropy", dest="entropy_coding", action="store_false", default=None,
                   help="fixed-width descriptors (Fig 9 ablation)")
    g.add_argument("--error-bound", type=float, default=None,
                   help="a frame's KG error (%%) past which the encoder warns that the closed loop diverged (default 10)")
    g.add_argument("--error-iframes", action="store_true", default=None,
                   help="code a frame whose error passes --error-bound again as an I-frame")
    p.add_argument("--backend", default="auto", help="cpu, opencl, auto or opencl:<device> (default auto)")
    p.add_argument("--threads", type=int, default=0, help="encoding threads (default 0: one per core; 1: none started)")


def _encode_kwargs(a):
    names = ("iframe_period", "step", "target_kg", "target_sted", "target_bpvf", "gop", "fits", "drift_max",
             "mixed_refs", "component_links", "temporal_filter", "decode_speed", "bases", "bits", "frame0_bits", "polar",
             "entropy_coding", "error_bound", "error_iframes")
    kw = {k: getattr(a, k) for k in names if getattr(a, k) is not None}
    if a.vertex_steps != "auto":
        kw["vertex_steps"] = a.vertex_steps == "on"
    return dict(kw, mode=a.mode, backend=a.backend, threads=a.threads, reorder="faces" if a.reorder_faces else a.reorder)


def cmd_encode(a):
    """`sac encode IN OUT.sac`: load, encode, write the stream."""
    import sac
    options = {"rest": a.rest} if a.rest else {}
    if a.object is not None:
        options["object"] = a.object   # Alembic: the mesh object to read
    if os.path.lexists(a.output) and not a.force:   # before the encode's time is spent
        raise FileExistsError("%s exists (use --force to overwrite)" % a.output)
    faces, frames = sac.load(a.input, **options)
    t = time.perf_counter()
    data = sac.encode(faces, frames, progress=_Progress("encode", a.quiet), **_encode_kwargs(a))
    dt = time.perf_counter() - t
    _write_bytes(a.output, data, a.force)
    info = sac.info(data)
    if not a.quiet:
        print("%s: %d frames x %d vertices -> %d bytes, %.3f bpvf, %.1f ms/frame"
              % (a.output, len(frames), frames.shape[1], len(data), info["bpvf"], 1e3 * dt / len(frames)))


def cmd_decode(a):
    """`sac decode IN.sac OUT`: decode frame by frame, write the animation."""
    import sac
    data = pathlib.Path(a.input).read_bytes()
    t = time.perf_counter()
    dec = sac.Decoder(data, backend=a.backend, threads=a.threads, postfilter=not a.no_postfilter)
    progress = _Progress("decode", a.quiet)
    frames = np.empty((dec.nframes, dec.nverts, 3), dtype=np.float32)
    for i in range(dec.nframes):
        dec.next_frame(frames[i])
        progress(i + 1, dec.nframes)
    dt = time.perf_counter() - t
    where = dec.backend
    sac.save(a.output, dec.faces, frames, overwrite=a.force, **({"rest": a.rest} if a.rest else {}))
    if not a.quiet:
        print("%s: %d frames decoded, %.1f ms/frame, predictions on %s" % (a.output, dec.nframes, 1e3 * dt / dec.nframes, where))


def cmd_info(a):
    """`sac info IN.sac`: the stream's header and section sizes."""
    import sac
    data = pathlib.Path(a.input).read_bytes()
    info = sac.info(data)
    for k in ("version_major", "version_minor", "mode", "nverts", "ntris", "nframes", "ncomponents", "bases",
              "bases_requested", "bits", "frame0_bits", "iframe_period", "gop", "intra_shift", "residual_coder",
              "connectivity", "mixed_refs", "component_links", "coding_order", "near_weight", "distance_weight",
              "temporal_filter", "vertex_steps", "order_free", "face_order_free", "polar", "entropy_coding"):
        print("%-16s %s" % (k, info[k]))
    for k in ("bytes_header", "bytes_mesh", "bytes_basis", "bytes_pframes", "bytes_iframes", "bytes_total"):
        print("%-16s %d" % (k, info[k]))
    print("%-16s %.4f" % ("bpvf", info["bpvf"]))
    print("%-16s %.4f" % ("bpvf_pframes", info["bpvf_pframes"]))


def cmd_eval(a):
    """`sac eval ORIG DECODED`: KG error and STED."""
    import sac
    faces, orig = sac.load(a.original)
    faces2, dec = sac.load(a.decoded)
    if orig.shape != dec.shape:
        raise ValueError("the animations differ in shape: %s and %s" % (orig.shape, dec.shape))
    if not np.array_equal(faces, faces2):
        raise ValueError("the animations have different connectivity")
    print("KG   %.6f %%" % sac.kg_error(orig, dec))
    print("STED %.6f" % sac.sted(faces, orig, dec))


def cmd_demo(a):
    """`sac demo [IN]`: encode and decode the bundled sample (or IN), print the figures."""
    import sac
    path = a.input or SAMPLE
    faces, frames = sac.load(path)
    t, n = frames.shape[0], frames.shape[1]
    print("input     %s: %d frames, %d vertices, %d triangles" % (pathlib.Path(path).name, t, n, len(faces)))
    start = time.perf_counter()
    data = sac.encode(faces, frames, progress=_Progress("encode", a.quiet), **_encode_kwargs(a))
    t_enc = time.perf_counter() - start
    start = time.perf_counter()
    _, dec = sac.decode(data, backend=a.backend, threads=a.threads)
    t_dec = time.perf_counter() - start
    info = sac.info(data)
    raw = frames.nbytes + faces.astype(np.int32).nbytes
    print("size      %d bytes raw (float32 positions + int32 faces) -> %d bytes (ratio %.1f:1)"
          % (raw, len(data), raw / len(data)))
    print("rate      %.3f bpvf (whole stream), %.3f bpvf (inter-coded frames alone)" % (info["bpvf"], info["bpvf_pframes"]))
    print("error     KG %.4f %%, STED %.5f" % (sac.kg_error(frames, dec), sac.sted(faces, frames, dec)))
    print("time      encode %.2f s (%.1f ms/frame), decode %.2f s (%.1f ms/frame), backend %s"
          % (t_enc, 1e3 * t_enc / t, t_dec, 1e3 * t_dec / t, sac.Context(a.backend).backend))
    if info["mode"] == "paper":
        print("settings  mode paper, l = %d bases (%d asked), %d bits" % (info["bases"], info["bases_requested"], info["bits"]))
    else:
        print("settings  mode predictive, grid step %.3g, %d frames per group (every vertex within 7.0 steps)"
              % (info["grid_step"], info["gop"]))


def main(argv=None):
    """Runs the `sac` command line on argv (default sys.argv[1:]); returns the exit status."""
    parser = argparse.ArgumentParser(prog="sac", description="Spectral Animation Compression of mesh animations.")
    parser.add_argument("--quiet", "-q", action="store_true", help="no progress output")
    sub = parser.add_subparsers(dest="command", required=True)
    p = sub.add_parser("encode", help="compress an animation (npz, OBJ or PLY sequence) into a .sac stream")
    p.add_argument("input", help="animation: .npz, OBJ/PLY folder or pattern, .pc2, .mdd, .glb, .gltf, .usd*, .abc")
    p.add_argument("output", help="the .sac stream to write")
    p.add_argument("--rest", help="a point cache's rest mesh (.obj/.ply/.npz with its faces; default: "
                                  "the file beside it with the same stem)")
    p.add_argument("--object", help="an Alembic (.abc) input's mesh object, by name (needed when it has several)")
    p.add_argument("--force", action="store_true", help="overwrite an existing output")
    _encode_args(p)
    p.set_defaults(func=cmd_encode)
    p = sub.add_parser("decode", help="decompress a .sac stream into an animation file")
    p.add_argument("input", help="the .sac stream")
    p.add_argument("output", help="animation to write, by extension: .npz, .obj/.ply pattern, .pc2, .mdd, "
                                  ".glb, .gltf, .usd*, .abc")
    p.add_argument("--rest", help="for a .pc2/.mdd output: where its rest mesh goes (default <stem>.obj)")
    p.add_argument("--force", action="store_true", help="overwrite an existing output")
    p.add_argument("--backend", default="auto")
    p.add_argument("--threads", type=int, default=0, help="decoding threads (default 0: one per core; 1: none started)")
    p.add_argument("--no-postfilter", action="store_true",
                   help="the frames as decoded, without the stream's output post-filter: faster, rougher")
    p.set_defaults(func=cmd_decode)
    p = sub.add_parser("info", help="print a stream's counts, options, section sizes and bpvf")
    p.add_argument("input")
    p.set_defaults(func=cmd_info)
    p = sub.add_parser("eval", help="KG error and STED of a decoded animation against the original")
    p.add_argument("original")
    p.add_argument("decoded")
    p.set_defaults(func=cmd_eval)
    p = sub.add_parser("demo", help="encode and decode the bundled sample and print size, rate, error and time")
    p.add_argument("input", nargs="?", help="an animation instead of the bundled sample")
    _encode_args(p)
    p.set_defaults(func=cmd_demo)
    _cli_tools.register(sub, _encode_args, _encode_kwargs)   # render, plot, batch
    args = parser.parse_args(argv)
    import warnings
    # the library's warnings (a diverging paper-mode encode) as one line on stderr, for this
    # command only (main may run inside another program)
    keep = warnings.formatwarning
    warnings.formatwarning = lambda message, category, *rest, **kw: "sac: warning: %s\n" % (message,)
    try:
        args.func(args)
    except (OSError, ValueError, TypeError, RuntimeError, ImportError, _SacError) as exc:
        print("sac: error: %s" % exc, file=sys.stderr)
        return 1
    finally:
        warnings.formatwarning = keep
    return 0


if __name__ == "__main__":
    sys.exit(main())
