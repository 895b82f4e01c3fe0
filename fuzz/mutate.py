#!/usr/bin/env python3
"""Mutation test of the decoder, independent of the libFuzzer targets: random byte flips,
truncations, insertions, deletions and overwritten runs applied to real streams (the bundled
sample python/sac/data/cloth_vellum_drape.npz in both modes, and small generated
animations), each case decoded in a separate worker process so that a crash is seen as a
crash: the worker must never die (by a signal, or by a sanitizer's exit), never hang, and
every case must end with a successful decode or a clean stream error.

    SAC_LIBRARY=build/libsac/libsac.so PYTHONPATH=python python3 fuzz/mutate.py [--cases 10000] [--seed 1]

Checked per case, besides survival:
  - the error is one a damaged stream may give (CORRUPT_STREAM, TRUNCATED_STREAM,
    CHECKSUM_MISMATCH, UNSUPPORTED_VERSION, UNSUPPORTED, BASIS_MISMATCH, NUMERICAL);
    BAD_MESH (an encoder's error), INVALID_ARGUMENT, OUT_OF_MEMORY, INTERNAL or a Python
    exception that is not a SacError is a failure;
  - the frames that decode before the damage are bit-identical to the intact stream's;
  - when the checksums were left alone, no frame at or after the damaged section decodes
    (the crc, length and order checks must catch it).
--device opencl:<name> decodes every case on that device as well (pass 2 of the predictive
mode on the device): the outcome (error name, or every frame's bits) must be the C path's.
The worker runs with a 2 GiB address-space limit (8 GiB with --device) (not under ASan), so a decoder that tries
to allocate far more than a stream can justify shows up as OUT_OF_MEMORY, a failure.
Failing inputs are written to --save (default /tmp/sac-mutate-failures). Exit status 1 if any.
"""
import argparse
import hashlib
import os
import pathlib
import select
import struct
import subprocess
import sys
import time
import zlib

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
SAMPLE = ROOT / "python" / "sac" / "data" / "cloth_vellum_drape.npz"
ALLOWED = {"SAC_ERROR_CORRUPT_STREAM", "SAC_ERROR_TRUNCATED_STREAM", "SAC_ERROR_CHECKSUM_MISMATCH",
           "SAC_ERROR_UNSUPPORTED_VERSION", "SAC_ERROR_UNSUPPORTED", "SAC_ERROR_BASIS_MISMATCH",
           "SAC_ERROR_NUMERICAL"}
CASE_TIMEOUT = 120.0


# ----------------------------------------------------------------------------- the worker

def decode_all(sac, data, backend):
    """(status, frame digests) of a case decoded on backend with 3 threads: 'ok', or
    'err <name>'."""
    digests, status = [], "ok"
    try:
        try:
            sac.info(data)
        except sac.errors.SacError:
            pass
        dec = sac.Decoder(data, backend=backend, threads=3)  # damaged streams on the pool too
        if backend != "cpu" and dec.info["mode"] == "predictive" and not dec.backend.startswith("opencl:"):
            return "err NOT_ON_DEVICE", digests
        for _ in range(dec.nframes):
            digests.append(hashlib.sha1(dec.next_frame().tobytes()).hexdigest()[:16])
        if len(digests) > 1:  # a range of frames that decoded gives the same frames
            got = dec.decode_range(1, len(digests) - 1)
            if [hashlib.sha1(g.tobytes()).hexdigest()[:16] for g in got] != digests[1:]:
                status = "err RANGE_DIFFERS"
        try:
            dec.next_frame()
            status = "err NO_END_OF_STREAM"
        except sac.errors.EndOfStreamError:
            pass
        dec.seek(0)
        dec.next_frame()
        dec.seek(dec.nframes - 1)
        dec.close()
    except sac.errors.SacError as exc:
        status = "err " + exc.name
    except Exception as exc:  # noqa: BLE001 - any other exception is a finding
        status = "err PYTHON_%s" % type(exc).__name__
    return status, digests


def worker():
    """Reads cases (u32 length + bytes) from stdin; answers one line per case:
    'ok <frame digests...>' or 'err <name> <frame digests...>'. With SAC_MUTATE_DEVICE set
    (an "opencl:<device>" backend) every case is decoded there too, and a different outcome
    is 'err BACKENDS_DIFFER'."""
    import resource
    device = os.environ.get("SAC_MUTATE_DEVICE")
    if "asan" not in os.environ.get("LD_PRELOAD", ""):
        lim = (8 if device else 2) << 30  # an OpenCL runtime maps far more than the decoder allocates
        resource.setrlimit(resource.RLIMIT_AS, (lim, lim))
    import sac
    src, out = sys.stdin.buffer, sys.stdout
    while True:
        head = src.read(4)
        if len(head) < 4:
            return
        data = src.read(struct.unpack("<I", head)[0])
        status, digests = decode_all(sac, data, "cpu")
        if device:
            other = decode_all(sac, data, device)
            if other != (status, digests):
                status = "err BACKENDS_DIFFER"
        out.write("%s %s\n" % (status, " ".join(digests)))
        out.flush()


class Worker:
    def __init__(self, device=None):
        self.p = None
        self.env = dict(os.environ, SAC_MUTATE_DEVICE=device) if device else None

    def start(self):
        self.p = subprocess.Popen([sys.executable, os.path.abspath(__file__), "--worker"], env=self.env, stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, stderr=subprocess.PIPE)

    def run(self, data):
        """(status line or None, death description or None)."""
        if self.p is None:
            self.start()
        try:
            self.p.stdin.write(struct.pack("<I", len(data)) + data)
            self.p.stdin.flush()
        except BrokenPipeError:
            pass
        ready, _, _ = select.select([self.p.stdout], [], [], CASE_TIMEOUT)
        line = self.p.stdout.readline().decode() if ready else None
        if line:
            return line.split(), None
        if not ready:
            self.p.kill()
            death = "hang (no answer in %.0f s)" % CASE_TIMEOUT
        else:
            death = None
        code = self.p.wait()
        err = self.p.stderr.read().decode(errors="replace")[-3000:]
        self.p = None
        if death is None:
            death = ("killed by signal %d" % -code) if code < 0 else ("exited with status %d" % code)
        return None, death + ("\n" + err if err else "")

    def close(self):
        if self.p is not None:
            self.p.stdin.close()
            self.p.wait()
            self.p = None


# ----------------------------------------------------------------------------- streams

def sheet(g, t, components=1, seed=0):
    rng = np.random.default_rng(seed)
    faces = []
    for y in range(g - 1):
        for x in range(g - 1):
            a = y * g + x
            faces += [(a, a + 1, a + g + 1), (a, a + g + 1, a + g)]
    faces = np.array(faces, dtype=np.int32)
    u, v = np.meshgrid(np.linspace(0, 1, g), np.linspace(0, 1, g))
    u, v = u.ravel(), v.ravel()
    frames = []
    for f in range(t):
        k = 0.35 * f
        x = np.sin(k * u) / k if k else u
        z = (1 - np.cos(k * u)) / k if k else 0 * u
        frames.append(np.stack([x, v + 0.02 * f * u, z], 1) + 0.002 * rng.standard_normal((g * g, 3)))
    frames = np.array(frames, dtype=np.float32)
    fs, ps = [faces], [frames]
    for c in range(1, components):
        fs.append(faces + c * g * g)
        ps.append(frames + np.float32(1.5 * c))
    return np.concatenate(fs), np.ascontiguousarray(np.concatenate(ps, axis=1))


def base_streams(quick):
    """(name, bytes) of the intact streams the cases are made from."""
    import sac
    out = []
    f, p = sheet(7, 6)
    f2, p2 = sheet(5, 7, components=2, seed=1)
    out.append(("sheet-paper", sac.encode(f, p, mode="paper", bases=10, bits=12, backend="cpu")))
    out.append(("sheet-predictive", sac.encode(f, p, mode="predictive", backend="cpu")))
    out.append(("two-components-paper-iframes", sac.encode(f2, p2, mode="paper", bases=8, bits=10, iframe_period=3,
                                                           polar=False, backend="cpu")))
    out.append(("two-components-predictive-iframes", sac.encode(f2, p2, mode="predictive", iframe_period=3,
                                                                backend="cpu")))
    out.append(("sheet-paper-fixedwidth", sac.encode(f, p, mode="paper", bases=6, bits=9, entropy_coding=False,
                                                     frame0_bits=12, backend="cpu")))
    out.append(("two-components-predictive-order-free", sac.encode(f2, p2, mode="predictive", reorder=True,
                                                                   backend="cpu")))
    out.append(("two-components-predictive-identity-fits", sac.encode(f2, p2, mode="predictive", decode_speed=3,
                                                                      iframe_period=3, backend="cpu")))  # format 2.1
    out.append(("two-components-predictive-fastest", sac.encode(f2, p2, mode="predictive", decode_speed=4,
                                                                iframe_period=3, backend="cpu")))  # no distance weights
    if not quick:
        faces, frames = sac.load(SAMPLE)
        out.append(("cloth-predictive", sac.encode(faces, frames[:10], mode="predictive", iframe_period=4,
                                                   backend="cpu")))
        out.append(("cloth-paper", sac.encode(faces, frames[:4], mode="paper", bases=30, bits=12, backend="cpu")))
    return out


def sections(data):
    """[(start, end)] of the sections after the header, as far as the framing holds."""
    out, p = [], 64
    while p + 12 <= len(data):
        (length,) = struct.unpack_from("<I", data, p + 4)
        if p + 12 + length > len(data):
            break
        out.append((p, p + 12 + length))
        p += 12 + length
    return out


def recrc(data):
    b = bytearray(data)
    if len(b) >= 64:
        struct.pack_into("<I", b, 60, zlib.crc32(bytes(b[:60])))
    for start, end in sections(b):
        struct.pack_into("<I", b, end - 4, zlib.crc32(bytes(b[start:end - 4])))
    return bytes(b)


# ----------------------------------------------------------------------------- mutations

KINDS = ("flip", "flip-recrc", "truncate", "insert", "delete", "run-recrc", "field-recrc")


def mutate(rng, data, kind):
    """(mutated bytes, offset of the first changed byte)."""
    n = len(data)
    b = bytearray(data)
    if kind in ("flip", "flip-recrc"):
        pos = sorted(int(x) for x in rng.integers(0, n, int(rng.integers(1, 5))))
        for q in pos:
            b[q] ^= int(rng.integers(1, 256))
        first = pos[0]
    elif kind == "truncate":
        first = int(rng.integers(0, n))
        return bytes(b[:first]), first
    elif kind == "insert":
        first = int(rng.integers(0, n + 1))
        b[first:first] = rng.integers(0, 256, int(rng.integers(1, 17)), dtype=np.uint8).tobytes()
        return bytes(b), first
    elif kind == "delete":
        first = int(rng.integers(0, n))
        del b[first:first + int(rng.integers(1, 17))]
        return bytes(b), first
    elif kind == "run-recrc":
        first = int(rng.integers(0, n))
        length = int(rng.integers(1, 33))
        fill = (0x00, 0xFF, int(rng.integers(0, 256)))[int(rng.integers(0, 3))]
        b[first:first + length] = bytes([fill]) * len(b[first:first + length])
    else:  # a u16/u32 field of the header or of a section's framing or payload start
        starts = [12 + o for o in (0, 4, 8, 16, 18, 20, 24)] + [s + 4 for s, _ in sections(data)] + \
                 [s + 8 for s, _ in sections(data)]
        first = starts[int(rng.integers(0, len(starts)))]
        value = int(rng.choice([0, 1, 2, 3, 0xFF, 0xFFFF, 0x10000, 0x7FFFFFFF, 0xFFFFFFFF,
                                int(rng.integers(0, 1 << 32))]))
        width = 2 if first in (12 + 16, 12 + 18) else 4
        if first + width <= n:
            struct.pack_into("<H" if width == 2 else "<I", b, first, value & (0xFFFF if width == 2 else 0xFFFFFFFF))
    out = bytes(b)
    if kind.endswith("recrc"):
        out = recrc(out)
    return out, first


def frame_of(data, offset):
    """The index of the first frame whose section (or anything before it) holds offset:
    0 for the header, MESH, GRID and BASIS; frame i for the i-th frame section."""
    secs = sections(data)
    nbefore = 0
    for start, end in secs:
        if data[start] in (1, 2, 5):  # MESH, BASIS, GRID
            nbefore += 1
            if offset < end:
                return 0
            continue
        if offset < end:
            return secs.index((start, end)) - nbefore + 1
    return len(secs) - nbefore + 1


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--cases", type=int, default=10000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--quick", action="store_true", help="the small streams only (no bundled sample)")
    ap.add_argument("--save", default="/tmp/sac-mutate-failures")
    ap.add_argument("--device", default="", help="an opencl:<device> backend: every case decodes there too, with the same outcome")
    ap.add_argument("--worker", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.worker:
        worker()
        return 0
    result = run(a.cases, a.seed, a.quick, a.save, verbose=True, device=a.device or None)
    return 1 if result["failures"] else 0


def run(cases, seed, quick, save=None, verbose=False, device=None):
    """Runs the cases; returns a summary dict (failures: a list of descriptions). device: an
    "opencl:<device>" backend on which every case decodes as well, with the same outcome."""
    rng = np.random.default_rng(seed)
    t0 = time.time()
    bases = base_streams(quick)
    w = Worker(device)
    refs = {}
    for name, data in bases:
        line, death = w.run(data)
        assert line and line[0] == "ok", (name, line, death)
        refs[name] = line[1:]
    counts, failures, outcome = {}, [], {}
    for i in range(cases):
        name, data = bases[i % len(bases)]
        kind = KINDS[int(rng.integers(0, len(KINDS)))]
        mutated, first = mutate(rng, data, kind)
        if mutated == data:
            continue
        counts[kind] = counts.get(kind, 0) + 1
        line, death = w.run(mutated)
        problem = None
        if death:
            problem = "the worker died: " + death
        else:
            status = line[0]
            code = line[1] if status == "err" else "ok"
            digests = line[2:] if status == "err" else line[1:]
            outcome[code] = outcome.get(code, 0) + 1
            ref = refs[name]
            if status == "err" and code not in ALLOWED:
                problem = "error %s is not a stream error" % code
            elif digests != ref[:len(digests)] and kind in ("truncate", "flip", "insert", "delete"):
                # with checksums intact, nothing before the damage may change
                bad = next(k for k in range(len(digests)) if digests[k] != ref[k])
                if bad < frame_of(data, first):
                    problem = "frame %d differs, though the damage is at byte %d (frame %d)" % (
                        bad, first, frame_of(data, first))
            if problem is None and not kind.endswith("recrc") and status == "ok":
                problem = "a damaged stream (crc left alone) decodes completely"
            if problem is None and not kind.endswith("recrc") and len(digests) > frame_of(data, first):
                problem = "%d frames decode, though the damage is in frame %d's section" % (
                    len(digests), frame_of(data, first))
        if problem:
            desc = "case %d (%s of %s at byte %d): %s" % (i, kind, name, first, problem)
            failures.append(desc)
            if save:
                os.makedirs(save, exist_ok=True)
                with open(os.path.join(save, "case-%d-%s-%s.sac" % (i, kind, name)), "wb") as fh:
                    fh.write(mutated)
            if verbose:
                print("FAIL", desc, flush=True)
        if verbose and (i + 1) % 1000 == 0:
            print("%6d cases, %d failures, %.0f s" % (i + 1, len(failures), time.time() - t0), flush=True)
    w.close()
    summary = {"cases": sum(counts.values()), "kinds": counts, "outcomes": outcome, "failures": failures,
               "seconds": time.time() - t0, "streams": [(n, len(d)) for n, d in bases]}
    if verbose:
        print("streams:", ", ".join("%s (%d bytes)" % s for s in summary["streams"]))
        print("cases: %d in %.0f s; by kind: %s" % (summary["cases"], summary["seconds"],
                                                   ", ".join("%s %d" % kv for kv in sorted(counts.items()))))
        print("outcomes:", ", ".join("%s %d" % kv for kv in sorted(outcome.items(), key=lambda kv: -kv[1])))
        print("failures: %d" % len(failures))
    return summary


if __name__ == "__main__":
    sys.exit(main())
