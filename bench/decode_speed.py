"""Decode speed of libsac's default mode at the target quality against Draco and meshoptimizer.

    python3 bench/decode_speed.py [--clips a,b,...] [--frames 48] [--repeat 3] [--json OUT]
                                  [--backend cpu] [--cache DIR] [--fresh] [--clock wall|cpu]
                                  [--large-size 464] [--large-frames 16] [--large-step 0.02]
                                  [--large-target] [--data DIR]
                                  [--decode-speed 0,1,2,3,4] [--order free|kept]
    python3 bench/decode_speed.py --tables OUT.json [--clock cpu] [--against BASE.json]

For every clip it decodes the same frames with each method, in one process, and prints the
time per frame (ms) and per vertex and frame (ns), the best of --repeat whole-clip decodes,
then the speed ratios peer time / libsac time (>= 1: libsac at least as fast), and the
streams' rate and error (bpvf, KG %, STED: libsac's own metrics on each method's output).
The tables show wall clock (--clock cpu: the smallest CPU time of this process, all its
threads, steadier on a busy machine); --json keeps both, and --tables FILE prints a saved
run's tables again.

Methods, each decoding from bytes in memory (no file I/O is timed):
- libsac, the default (predictive) mode, order-free (reorder=True), rate-controlled to the
  target (target_sted=0.02, target_kg=0.5), backend --backend. Timed as a player's loop
  (sac.Decoder created, then next_frame into one reused (n, 3) buffer), as decode_range(0, t)
  into one (t, n, 3) buffer where sac.Decoder has it, and as sac.decode (a new array and the
  faces too); the decoder's creation is in every one. The ratios' base is the faster of the
  loop and decode_range. With 1 thread, and with every CPU of this process: through
  sac.Context(threads=) where it takes them, else a `threads` argument of sac.decode and
  sac.Decoder, else the all-threads columns say "n/a (no thread option)".
- Draco (bench/peers/draco_frames: one mesh per frame, 12 bits, compression level 10): timed,
  DracoPy.decode of every frame's buffer and its positions array.
- meshoptimizer (bench/peers/meshopt_delta and meshopt_zstd: 12-bit positions as 4 x uint16,
  frame-to-frame deltas, one encode_vertex_buffer per frame; with and without zstd-19 on the
  index and vertex streams): timed, the codec's own calls alone: the zstd decompressions, the
  index buffer's decode and every frame's decode_vertex_buffer (to bytes: its uint16 path
  overflows). The deltas' sum and the dequantization, which a player does with a vector add and
  on the GPU (KHR_mesh_quantization), are not timed, so these times are a lower bound: a ratio
  against them is in the peer's favour.
The peers are single-threaded; they have one time, shown against both of libsac's.

Clips: the shared animations (../shared/data; one that is absent is skipped with a message),
the bundled cloth_vellum_drape (python/sac/data) and "grid": a generated --large-size squared
vertex grid (464: 215k vertices) with gentle bumps, animated by bench/scaling.py's smooth
twist and travelling bend wave over --large-frames frames, which libsac codes at a fixed step
(--large-step, default the encoder's 0.02 mean edge lengths, order-free) since rate control
would take many passes over 200k vertices (--large-target: at the target all the same); its
row says which. Of each animation the first --frames frames are coded.

--decode-speed LEVELS (e.g. 0,1,2,3) codes each clip once per listed level of the encoder's
decode_speed option (each with the option given, where the binding has it: since libsac 1.3.0 the
default is level 1; a binding without it, such as 0.10.0's, codes level 0 alone, its only one) and times the levels' decodes and the peers' round by round
(each round decodes every level and every peer once; the best of --repeat rounds is kept), so
that the levels and Draco share the machine's state; each level is a row (its clip shown as
"clip ds=k") and a further table gives each level's rate, error and times with Draco's time
over libsac's. Without it, one stream per clip with the encoder's default, each method's
repetitions in a row (as before). --order kept codes with reorder=False (the order kept)
instead of order-free; grid keeps its own options. --options JSON adds encoder options to the
animations' (e.g. '{"mixed_refs": 0}'; they are part of the cache's key).

--tables OUT.json --against BASE.json prints, for the clips (and levels) of OUT's rows that
BASE's rows have too, libsac's rate and error in each and OUT's bpvf over BASE's (e.g. one
library version against another, each run with its own SAC_LIBRARY).

libsac's streams are cached (encoding at the target takes minutes): --cache (default
~/.cache/libsac-bench/decode_speed or $XDG_CACHE_HOME/libsac-bench/decode_speed), one file per
clip, frame count, encoder options, library version and input hash; --fresh encodes again.
The peers' streams are encoded every run (seconds). bench/README.md has what it measured.
"""
import argparse
import gc
import hashlib
import inspect
import json
import os
import pathlib
import sys
import time
import zipfile

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))
from bench import rd, scaling  # noqa: E402  (rd imports sac, from python/ if it is not installed)
from bench.peers import _common as pc, draco_frames, meshopt_delta  # noqa: E402

sac = rd.sac
SHARED = ["pdance", "pjump", "samba", "chickencrossing", "horse_collapse"]
BUNDLED = ROOT / "python" / "sac" / "data"
DEFAULT_CLIPS = SHARED + ["cloth_vellum_drape", "grid"]
TARGET = {"target_sted": rd.STED_TARGET, "target_kg": rd.KG_TARGET, "reorder": True}
PEER_BITS = 12
NO_THREADS = "n/a (no thread option)"


# ---- clips -------------------------------------------------------------------------------------

def grid_mesh(size):
    """A size x size vertex grid over the unit square in the xy plane, z a gentle bump field:
    (faces (2 (size-1)^2, 3) int32, vertices (size^2, 3) float64)."""
    u = np.linspace(0.0, 1.0, size)
    x, y = np.meshgrid(u, u, indexing="ij")
    z = 0.03 * np.sin(3 * np.pi * x) * np.sin(3 * np.pi * y)
    verts = np.stack([x.ravel(), y.ravel(), z.ravel()], 1)
    i, j = np.meshgrid(np.arange(size - 1), np.arange(size - 1), indexing="ij")
    a = (i * size + j).ravel()
    b, c, d = a + size, a + 1, a + size + 1
    faces = np.concatenate([np.stack([a, b, c], 1), np.stack([c, b, d], 1)])
    return faces.astype(np.int32), verts


def load_clip(name, a):
    """(faces, frames, encoder options) or None (with a message) where the clip is absent. The
    animations' options: the target, with --order's reorder and --options (decode_speed is added
    per level)."""
    if name == "grid":
        faces, verts = grid_mesh(a.large_size)
        options = dict(TARGET) if a.large_target else {"step": a.large_step, "reorder": True}
        return faces, scaling.animate(verts, a.large_frames), options
    folder = BUNDLED if (BUNDLED / (name + ".npz")).exists() else pathlib.Path(a.data)
    if not (folder / (name + ".npz")).exists():
        print("decode_speed: no %s in %s, skipped" % (name, folder), flush=True)
        return None
    faces, frames = rd.load_animation(name, folder, a.frames)
    return faces, frames, dict(TARGET, reorder=getattr(a, "order", "free") == "free", **getattr(a, "options", {}))


# ---- libsac's stream, cached -------------------------------------------------------------------

def cache_dir(a):
    if a.cache:
        return pathlib.Path(a.cache)
    base = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    return pathlib.Path(base) / "libsac-bench" / "decode_speed"


def libsac_stream(name, faces, frames, options, a):
    """(stream bytes, vertex map, encode seconds or None when cached) for the clip, encoded with
    `options` on --backend, or read from the cache (written after an encode)."""
    h = hashlib.sha1(np.ascontiguousarray(faces).tobytes())
    h.update(np.ascontiguousarray(frames).tobytes())
    h.update(rd.params_str(options).encode())
    path = cache_dir(a) / ("%s-%df-sac%s-%s.npz" % (name, len(frames), sac.__version__, h.hexdigest()[:12]))
    if path.exists() and not a.fresh:
        try:
            with np.load(path) as z:
                data, vmap = z["data"].tobytes(), z["vertex_map"]
            sac.info(data)
            return data, vmap, None
        except (sac.SacError, OSError, ValueError, KeyError, zipfile.BadZipFile) as e:  # unreadable: replaced
            print("decode_speed: %s unreadable (%s): encoding again" % (path, e), flush=True)
    print("decode_speed: %s: encoding %d frames x %d vertices (%s)..."
          % (name, len(frames), frames.shape[1], rd.params_str(options)), flush=True)
    t0 = time.perf_counter()
    res = sac.encode_with_details(faces, frames, backend=a.backend, **options)
    seconds = time.perf_counter() - t0
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.npz")
    vmap = res.stats.get("vertex_map")  # absent where the order is kept: the input's own
    vmap = np.arange(frames.shape[1], dtype=np.uint32) if vmap is None else vmap
    np.savez(tmp, data=np.frombuffer(res.data, np.uint8), vertex_map=vmap)
    os.replace(tmp, path)
    print("decode_speed: %s: encoded in %.0f s, cached as %s" % (name, seconds, path), flush=True)
    return res.data, vmap, seconds


# ---- timing ------------------------------------------------------------------------------------

def best_of(repeat, fn):
    """{"wall": s, "cpu": s}: the smallest wall-clock and the smallest CPU time (this process,
    all threads) of `repeat` calls of fn(), with the garbage collector off."""
    walls, cpus = [], []
    gc.collect()
    gc.disable()
    try:
        for _ in range(repeat):
            t0, c0 = time.perf_counter(), time.process_time()
            fn()
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
    finally:
        gc.enable()
    return {"wall": min(walls), "cpu": min(cpus)}


def rounds(repeat, jobs):
    """{key: {"wall": s, "cpu": s}}: like best_of(), but round by round: each of `repeat` rounds
    calls every job (a dict key -> fn) once, in order, so that all jobs see the same spells of a
    shared machine's load."""
    walls = {k: [] for k in jobs}
    cpus = {k: [] for k in jobs}
    gc.collect()
    gc.disable()
    try:
        for _ in range(repeat):
            for k, fn in jobs.items():
                t0, c0 = time.perf_counter(), time.process_time()
                fn()
                walls[k].append(time.perf_counter() - t0)
                cpus[k].append(time.process_time() - c0)
    finally:
        gc.enable()
    return {k: {"wall": min(walls[k]), "cpu": min(cpus[k])} for k in jobs}


def takes(fn, name):
    """Whether fn (a function or a class) has a keyword parameter `name`."""
    return name in inspect.signature(fn).parameters


def thread_setups(backend, all_threads):
    """How the decode calls are given 1 thread and all threads: {"1": kwargs, "all": kwargs or
    None (no way to ask), "how": what was found}. Through sac.Context(threads=) where it takes
    them (one context per count, made here, outside the timing), else through a `threads`
    argument of sac.decode and sac.Decoder (each call then makes its own context), else the
    binding's own default for "1"."""
    if takes(sac.Context, "threads"):
        return {"1": {"context": sac.Context(backend, threads=1)},
                "all": {"context": sac.Context(backend, threads=all_threads)}, "how": "sac.Context(threads=)"}
    if takes(sac.decode, "threads") and takes(sac.Decoder, "threads"):
        return {"1": {"backend": backend, "threads": 1}, "all": {"backend": backend, "threads": all_threads},
                "how": "threads= of sac.decode and sac.Decoder"}
    return {"1": {"context": sac.Context(backend)}, "all": None, "how": NO_THREADS}


def libsac_calls(data, n, t, kw):
    """{"decode", "player", "range": a function that decodes the whole stream once, or None} of
    one thread setting (kw: the decode calls' keywords; None: no such setting, all None).
    player: a Decoder, then next_frame into one reused buffer; range: a Decoder, then
    decode_range(0, t) into one (t, n, 3) buffer, where the binding has it; decode: sac.decode."""
    if kw is None:
        return {"decode": None, "player": None, "range": None}
    frame, frames = np.empty((n, 3), dtype=np.float32), np.empty((t, n, 3), dtype=np.float32)

    def player():
        dec = sac.Decoder(data, **kw)
        for _ in range(t):
            dec.next_frame(frame)
        dec.close()

    def ranged():
        dec = sac.Decoder(data, **kw)
        dec.decode_range(0, t, frames)
        dec.close()
    return {"decode": lambda: sac.decode(data, **kw), "player": player,
            "range": ranged if hasattr(sac.Decoder, "decode_range") else None}


def libsac_times(data, n, t, kw, repeat):
    """{"decode", "player", "range": best_of() times or None} of one thread setting (see
    libsac_calls), each call's repetitions in a row."""
    return {k: None if fn is None else best_of(repeat, fn) for k, fn in libsac_calls(data, n, t, kw).items()}


def fastest(times, clock="wall"):
    """The faster on `clock` of a thread setting's player loop and decode_range: (times, which)
    or (None, None)."""
    ways = [(times[k], k) for k in ("player", "range") if times.get(k) is not None]
    return min(ways, key=lambda w: w[0][clock]) if ways else (None, None)


def draco_call(data):
    """A function that decodes every frame of a Draco stream once (DracoPy, and its positions)."""
    bufs = draco_frames._frames(data)

    def once():
        for b in bufs:
            pc.DracoPy.decode(b).points
    return once


def spans(reader, count):
    """The (start, end) in the reader's buffer of its next `count` sections."""
    out = []
    for _ in range(count):
        size = len(reader.get())
        out.append((reader.pos - size, reader.pos))
    return out


def meshopt_call(data, post):
    """A function that runs the codec's calls alone once (see the module's doc): zstd, the index
    and the vertex decodes, each frame's bytes cut from its buffer at offsets found beforehand."""
    mo = pc.meshoptimizer
    r = pc.Reader(data)
    t, n, m, _bits = r.get_struct("IIIB")
    r.get(), r.get()  # lo, step: the dequantization, not timed
    ib = r.get()
    if post == "zstd":
        packed = r.get()
        at = spans(pc.Reader(pc.decompress(packed)), t)
    else:
        at = spans(r, t)

    def once():
        ibuf, buf = (pc.decompress(ib), pc.decompress(packed)) if post == "zstd" else (ib, data)
        mo.decode_index_buffer(m * 3, 4, ibuf)
        for lo, hi in at:
            mo.decode_vertex_buffer(n, 8, buf[lo:hi])
    return once


def quality(faces, frames, dec, perm):
    """(KG %, STED) of a method's decoded frames, perm[i] the decoded index of input vertex i
    (per frame when 2-D)."""
    perm = np.asarray(perm)
    if perm.ndim == 2:
        out = np.stack([np.asarray(d)[p] for d, p in zip(dec, perm)])
    else:
        out = np.asarray(dec)[:, perm]
    out = np.ascontiguousarray(out, dtype=np.float32)
    return float(sac.kg_error(frames, out)), float(sac.sted(faces, frames, out))


# ---- one clip ----------------------------------------------------------------------------------

def sac_entry(faces, frames, stream, setups):
    """A libsac stream's rate and error (decoded on 1 thread), not its times. stream: (bytes,
    vertex map, encode seconds or None), as libsac_stream()'s."""
    data, vmap, enc_s = stream
    t, n, _ = frames.shape
    info = sac.info(data)
    _, dec = sac.decode(data, **setups["1"])
    kg, st = quality(faces, frames, dec, vmap)
    # the stream's format version: the cache keys on sac.__version__, which a format change may keep
    fmt = "%s.%s" % (info.get("version_major", "?"), info.get("version_minor", "?"))
    return {"bytes": len(data), "bpvf": 8.0 * len(data) / (n * t), "kg": kg, "sted": st, "format": fmt,
            "grid_step": info["grid_step"], "vertex_steps": info["vertex_steps"], "encode_s": enc_s}


PEER_CALLS = {"draco": (draco_frames, draco_call), "meshopt": (meshopt_delta, lambda d: meshopt_call(d, None)),
              "meshopt_zstd": (meshopt_delta, lambda d: meshopt_call(d, "zstd"))}


def peer_entry(key, faces, frames):
    """(the peer's rate and error, its stream) or None (with a message) where it is unavailable."""
    mod = PEER_CALLS[key][0]
    ok, why = mod.available()
    if not ok:
        print("decode_speed: %s skipped (%s)" % (key, why), flush=True)
        return None
    t, n, _ = frames.shape
    kw = {} if mod is draco_frames else {"post": "zstd" if key == "meshopt_zstd" else None}
    d = mod.encode(faces, frames, bits=PEER_BITS, **kw)
    _, pdec = mod.decode(d, **kw)
    kg, st = quality(faces, frames, pdec, mod.match(faces, frames, d))
    return {"bytes": len(d), "bpvf": 8.0 * len(d) / (n * t), "kg": kg, "sted": st, "version": mod.version()}, d


def clip_row(name, faces, frames, options):
    t, n, _ = frames.shape
    return {"clip": name, "n": n, "m": len(faces), "t": t, "coding": "target" if "target_sted" in options
            else "step %g" % options["step"], "options": rd.params_str(options)}


def measure_clip(name, a, setups):
    """One clip's row: the encoder's default stream, then each method's repetitions in a row."""
    clip = load_clip(name, a)
    if clip is None:
        return None
    faces, frames, options = clip
    t, n, _ = frames.shape
    row = clip_row(name, faces, frames, options)
    stream = libsac_stream(name, faces, frames, options, a)
    row["sac"] = sac_entry(faces, frames, stream, setups)
    load = [os.getloadavg()[0]]
    for th in ("1", "all"):
        row["sac"][th] = libsac_times(stream[0], n, t, setups[th], a.repeat)
    for key, (_mod, call) in PEER_CALLS.items():
        peer = peer_entry(key, faces, frames)
        if peer is not None:
            row[key] = dict(peer[0], time=best_of(a.repeat, call(peer[1])))
    load.append(os.getloadavg()[0])
    row["load"] = load
    return row


def takes_decode_speed():
    """Whether this binding's encoder has the decode_speed option (libsac 1.0.0 and later)."""
    codec = getattr(sac, "codec", None)
    return "decode_speed" in getattr(codec, "_OPTIONS", {})


def measure_levels(name, a, setups, levels):
    """One row per decode_speed level of the clip (its "clip" "name ds=k", "decode_speed" k,
    the peers' entries the same in each): every level's stream and the peers' timed round by
    round (rounds())."""
    clip = load_clip(name, a)
    if clip is None:
        return None
    faces, frames, options = clip
    t, n, _ = frames.shape
    rows, jobs = {}, {}
    for k in levels:
        opts = dict(options, decode_speed=k) if k or takes_decode_speed() else dict(options)
        stream = libsac_stream(name, faces, frames, opts, a)
        row = dict(clip_row(name, faces, frames, opts), clip="%s ds=%d" % (name, k), decode_speed=k)
        row["sac"] = sac_entry(faces, frames, stream, setups)
        rows[k] = row
        for th in ("1", "all"):
            for mode, fn in libsac_calls(stream[0], n, t, setups[th]).items():
                if fn is not None:
                    jobs[(k, th, mode)] = fn
    peers = {}
    for key, (_mod, call) in PEER_CALLS.items():
        peer = peer_entry(key, faces, frames)
        if peer is not None:
            peers[key] = peer[0]
            jobs[key] = call(peer[1])
    load = [os.getloadavg()[0]]
    times = rounds(a.repeat, jobs)
    load.append(os.getloadavg()[0])
    for k, row in rows.items():
        for th in ("1", "all"):
            row["sac"][th] = {mode: times.get((k, th, mode)) for mode in ("decode", "player", "range")}
        for key, entry in peers.items():
            row[key] = dict(entry, time=times[key])
        row["load"] = load
    return [rows[k] for k in levels]


# ---- report ------------------------------------------------------------------------------------

def per_frame(row, times, clock):
    """'ms/frame (ns/vertex)' of a whole clip's best_of() times ("wall" or "cpu")."""
    if times is None:
        return NO_THREADS
    s = times[clock]
    return "%.3f (%.0f)" % (1e3 * s / row["t"], 1e9 * s / (row["t"] * row["n"]))


PEERS = (("draco", "Draco"), ("meshopt", "meshopt"), ("meshopt_zstd", "meshopt + zstd"))


def tables(rows, clock):
    """The report as markdown: speed and ratios on `clock` ("wall" or "cpu"), rate and error.
    The decode_range columns appear where a row has them (libsac builds with the method)."""
    what = "wall clock" if clock == "wall" else "CPU time of this process, all its threads"
    ways = [("1", "player", "libsac 1 thread"), ("all", "player", "libsac all threads")]
    if any(r["sac"][th].get("range") for r in rows for th in ("1", "all")):
        ways += [("1", "range", "decode_range 1 thread"), ("all", "range", "decode_range all threads")]
    ways.append(("1", "decode", "sac.decode 1 thread"))
    head = ["clip", "vertices", "frames"] + [w[2] for w in ways] + [p[1] for p in PEERS]
    lines = ["Decode time (%s), ms per frame (ns per vertex and frame), best of the repetitions; libsac's "
             "player loop (Decoder + next_frame), decode_range where it exists, and sac.decode:" % what, "",
             "| %s |" % " | ".join(head), "|%s" % ("---|" * len(head))]
    for r in rows:
        cells = [per_frame(r, r["sac"][th].get(mode), clock) for th, mode, _ in ways]
        cells += [per_frame(r, r[k]["time"], clock) if k in r else "-" for k, _ in PEERS]
        lines.append("| %s | %d | %d | %s |" % (r["clip"], r["n"], r["t"], " | ".join(cells)))
    lines += ["", "Speed ratio, peer time / libsac time (libsac's faster of the player loop and "
              "decode_range; >= 1: libsac at least as fast), 1 thread / all threads:", "",
              "| clip | %s |" % " | ".join("libsac/" + p[1] for p in PEERS), "|---|---|---|---|"]
    for r in rows:
        best = [fastest(r["sac"][th])[0] for th in ("1", "all")]
        cells = ["-" if k not in r else " / ".join(NO_THREADS if b is None else "%.3g" % (r[k]["time"][clock] / b[clock])
                                                   for b in best) for k, _ in PEERS]
        lines.append("| %s | %s |" % (r["clip"], " | ".join(cells)))
    lines += ["", "Rate and error of the streams timed: bpvf (KG %, STED):", "",
              "| clip | libsac coding | libsac | %s |" % " | ".join(p[1] for p in PEERS), "|---|---|---|---|---|---|"]
    for r in rows:
        cells = ["%.3f (%.3f, %.4f)" % (r[k]["bpvf"], r[k]["kg"], r[k]["sted"]) if k in r else "-"
                 for k in ("sac",) + tuple(k for k, _ in PEERS)]
        coding = r["coding"] + (" (format %s)" % r["sac"]["format"] if "format" in r["sac"] else "")
        lines.append("| %s | %s | %s |" % (r["clip"], coding, " | ".join(cells)))
    if any("decode_speed" in r for r in rows):
        lines += ["", levels_table(rows, clock)]
    return "\n".join(lines)


def levels_table(rows, clock):
    """The decode_speed levels' rows as one markdown table: rate (and over the clip's level 0),
    error, libsac's time (the faster of the player loop and decode_range) on 1 and all threads,
    Draco's, libsac's speed-up over level 0 on 1 thread, and Draco's time over libsac's (>= 1:
    libsac at least as fast). On the CPU clock the all-threads time is every thread's work, not
    the time a player waits: the table then adds the all-threads wall clock, and the
    all-threads ratio is on the wall clock."""
    cpu = clock == "cpu"
    what = "CPU time of this process, all its threads" if cpu else "wall clock"
    head = ["clip", "level", "bpvf (over level 0)", "STED", "KG %", "libsac 1 thread", "libsac all threads"]
    head += ["libsac all threads, wall"] if cpu else []
    head += ["Draco", "speed-up over level 0, 1 thread", "Draco / libsac 1 thread",
             "Draco / libsac all threads" + (", wall" if cpu else "")]
    lines = ["Decode-speed levels (%s, ms per frame, best of the rounds):" % what, "",
             "| %s |" % " | ".join(head), "|" + "---|" * len(head)]
    level0 = {r["clip"].split(" ds=")[0]: r for r in rows if r.get("decode_speed") == 0}

    def ms(r, times, clk):
        return "-" if times is None else "%.3f" % (1e3 * times[clk] / r["t"])

    def ratio(num, den, clk):
        return "-" if num is None or den is None else "%.3g" % (num[clk] / den[clk])
    for r in rows:
        if "decode_speed" not in r:
            continue
        one, every = (fastest(r["sac"][th], clock)[0] for th in ("1", "all"))
        every_wall = fastest(r["sac"]["all"], "wall")[0]
        base = level0.get(r["clip"].split(" ds=")[0])
        one0 = fastest(base["sac"]["1"], clock)[0] if base else None
        draco = r.get("draco", {}).get("time")
        bpvf = "%.4f" % r["sac"]["bpvf"] + (" (%.4f)" % (r["sac"]["bpvf"] / base["sac"]["bpvf"]) if base else "")
        cells = [r["clip"].split(" ds=")[0], "%d" % r["decode_speed"], bpvf, "%.4f" % r["sac"]["sted"],
                 "%.3f" % r["sac"]["kg"], ms(r, one, clock), ms(r, every, clock)]
        cells += [ms(r, every_wall, "wall")] if cpu else []
        cells += [ms(r, draco, clock), ratio(one0, one, clock), ratio(draco, one, clock),
                  ratio(draco, every_wall, "wall")]
        lines.append("| %s |" % " | ".join(cells))
    return "\n".join(lines)


def against_table(rows, base_rows, names):
    """libsac's rate and error in `rows` against `base_rows` (names: their two labels), matched
    by clip and decode_speed level (a row without one: level 0, the default), with the bpvf
    ratio rows / base; clips in only one are left out."""
    def key(r):
        return r["clip"].split(" ds=")[0], r.get("decode_speed", 0)
    base = {key(r): r for r in base_rows}
    lines = ["libsac's rate, %s against %s: bpvf (STED, KG %%) and the bpvf ratio:" % (names[0], names[1]), "",
             "| clip | options | %s | %s | bpvf ratio |" % (names[1], names[0]), "|---|---|---|---|---|"]
    for r in rows:
        b = base.get(key(r))
        if b is None:
            continue
        cells = ["%.4f (%.4f, %.3f)" % (x["sac"]["bpvf"], x["sac"]["sted"], x["sac"]["kg"]) for x in (b, r)]
        lines.append("| %s | %s | %s | %s | %.4f |" % (r["clip"], r["options"], cells[0], cells[1],
                                                      r["sac"]["bpvf"] / b["sac"]["bpvf"]))
    return "\n".join(lines)


def parse_levels(text):
    """--decode-speed's comma-separated levels, each an int in 0..4, no repeats; [] for ''."""
    levels = []
    for part in filter(None, text.split(",")):
        if not part.strip().isdigit() or int(part) > 4 or int(part) in levels:
            raise ValueError("--decode-speed takes distinct levels in 0..4, comma-separated; got %r" % text)
        levels.append(int(part))
    return levels


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--clips", default=",".join(DEFAULT_CLIPS), help="comma-separated (default: %(default)s)")
    ap.add_argument("--frames", type=int, default=48, help="the first N frames of each animation (0: all; default 48)")
    ap.add_argument("--repeat", type=int, default=3, help="whole-clip decodes per method, the best kept (default 3)")
    ap.add_argument("--json", default="", help="write the results here")
    ap.add_argument("--data", default=str(rd.DATA), help="the shared animations (default: ../shared/data)")
    ap.add_argument("--backend", default="cpu", help="libsac's backend (default: cpu)")
    ap.add_argument("--large-size", type=int, default=464, help="grid: vertices per side (default 464: 215k)")
    ap.add_argument("--large-frames", type=int, default=16, help="grid: frames (default 16)")
    ap.add_argument("--large-step", type=float, default=0.02, help="grid: libsac's fixed step (default 0.02)")
    ap.add_argument("--large-target", action="store_true", help="grid: rate control to the target instead")
    ap.add_argument("--cache", default="", help="libsac's stream cache (default ~/.cache/libsac-bench/decode_speed)")
    ap.add_argument("--fresh", action="store_true", help="encode libsac's streams again (replacing the cache)")
    ap.add_argument("--clock", default="wall", choices=("wall", "cpu"), help="the tables' time (default wall)")
    ap.add_argument("--tables", default="", metavar="JSON", help="only print the tables of a --json file")
    ap.add_argument("--against", default="", metavar="BASE_JSON",
                    help="with --tables: libsac's bpvf in that run against this saved run's, clip by clip")
    ap.add_argument("--decode-speed", default="", metavar="LEVELS",
                    help="code and time each clip at these decode_speed levels, e.g. 0,1,2,3 (default: the "
                         "encoder's default only)")
    ap.add_argument("--order", default="free", choices=("free", "kept"),
                    help="the animations' libsac coding: order-free (reorder=True, default) or the order kept")
    ap.add_argument("--options", default="{}", metavar="JSON",
                    help="further encoder options for the animations, e.g. '{\"mixed_refs\": 0}' (default: none)")
    a = ap.parse_args(argv)
    try:
        a.options = json.loads(a.options)
    except ValueError as e:
        ap.error("--options: not JSON (%s)" % e)
    if not isinstance(a.options, dict) or {"target_sted", "target_kg", "reorder", "decode_speed"} & set(a.options):
        ap.error("--options: a JSON object of encoder options other than the target, reorder and decode_speed")
    if a.against and not a.tables:
        ap.error("--against goes with --tables")
    if a.tables:
        run = json.loads(pathlib.Path(a.tables).read_text())
        if not a.against:
            print(tables(run["rows"], a.clock))
            return
        base = json.loads(pathlib.Path(a.against).read_text())
        names = ["%s (libsac %s%s)" % (path, r["meta"].get("sac_version", "?"),
                                       ", " + r["meta"]["sac_library"] if r["meta"].get("sac_library") else "")
                 for r, path in ((run, a.tables), (base, a.against))]
        print(against_table(run["rows"], base["rows"], names))
        return
    if a.repeat < 1 or a.frames < 0 or a.large_size < 2 or a.large_frames < 1 or a.large_step <= 0:
        ap.error("--repeat, --large-size, --large-frames and --large-step must be positive, --frames >= 0")
    try:
        levels = parse_levels(a.decode_speed)
    except ValueError as e:
        ap.error(str(e))
    if levels and "decode_speed" not in (sac.encode.__doc__ or ""):  # encode takes **options: its doc
        ap.error("--decode-speed: this libsac (%s) has no decode_speed option" % sac.__version__)
    all_threads = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    setups = thread_setups(a.backend, all_threads)
    print("decode_speed: threads through %s; all threads = %d" % (setups["how"], all_threads), flush=True)
    started = time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime())
    rows = []
    for name in filter(None, a.clips.split(",")):
        got = measure_levels(name, a, setups, levels) if levels else measure_clip(name, a, setups)
        if got is not None:
            got = got if levels else [got]
            rows += got
            print("decode_speed: %s done (load %.1f-%.1f)" % (name, min(got[0]["load"]), max(got[0]["load"])),
                  flush=True)
    print(tables(rows, a.clock))
    if a.json:
        meta = {"command": " ".join(["python3", "bench/decode_speed.py"] + (argv or sys.argv[1:])),
                "started": started, "ended": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
                "sac_version": sac.__version__, "backend": a.backend, "repeat": a.repeat, "cpus": all_threads,
                "decode_speed": levels, "order": a.order, "options": a.options, "sac_library": os.environ.get("SAC_LIBRARY", ""),
                "threads_option": setups["how"],
                "units": "times: {wall, cpu} seconds per whole clip (t frames), the best of repeat"}
        pathlib.Path(a.json).write_text(json.dumps({"meta": meta, "rows": rows}, indent=1))
        print("decode_speed: wrote %s" % a.json)


if __name__ == "__main__":
    main()
