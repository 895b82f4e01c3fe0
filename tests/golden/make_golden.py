#!/usr/bin/env python3
"""Writes the golden streams of tests/c/test_golden.c (run from the repository root; only
when the bitstream or the decoder's arithmetic changes on purpose):

    SAC_LIBRARY=build/libsac/libsac.so PYTHONPATH=python python3 tests/golden/make_golden.py

Valid streams are encoded from small deterministic animations (small enough that the basis
comes from the BLAS-free dense eigensolver, so the decoded bytes do not depend on the BLAS
build) and recorded with the SHA-256 of their decoded frames (float32, little-endian,
frame-major). Damaged streams are derived from the first one, each with the error it must
give and the number of frames that decode before it (-1: sac_decoder_create refuses it).
Everything goes to MANIFEST.txt next to this file; test_golden.c reads only that and the
streams.

Streams named *-v1.0-* were written by libsac 0.1.0 (format 1.0, P-frames only), those named
*-v1.1-* by libsac 0.2.0 (format 1.1: B-frames, the rigid fit only), those named *-v1.2-* by
libsac 0.3.0 (format 1.2: local fits; frame 0 on the inter grid), those named *-v1.3-* by
libsac 0.4.0 (format 1.3: a finer frame 0, the traversal connectivity coder; the residual
coder of 1.0 to 1.3), those named *-v1.4-* by libsac 0.5.0 (format 1.4: the residual coder
that carries its models, the vertex numbering of reorder="faces"), those named *-v1.5-* by
libsac 0.6.1 (format 1.5: both orders kept as connectivity 3), those named *-v1.6-* by libsac
0.7.1 (format 1.6: mixed references), those named *-v1.7-* by libsac 0.8.1 (format 1.7: the
vertex order, the ring weights, the component links), those named *-v1.8-* by libsac 0.9.0
(format 1.8: the temporal post-filter), those named *-v1.9-* by libsac 0.10.0 (format 1.9:
vertex steps; the paper mode's too), those named *-v2.0-* at main 0c03050, before libsac
1.0.0 (format 2.0: Horn's rotation in the local fits; the predictive mode writes 2.1 since
libsac 1.2.0); all are frozen: this
script keeps them and their manifest lines as they are, so that every later decoder is
checked against what those versions decoded.
"""
import hashlib
import os
import struct
import sys
import zlib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, os.pardir, os.pardir, "python"))
import sac  # noqa: E402


def sheet(g, t, components=1, grade=1):
    """A g x g sheet that bends, shears and (second component) slides over t frames; grade > 1
    spaces its columns as u ** grade (small triangles at u = 0, large at u = 1)."""
    faces = []
    for y in range(g - 1):
        for x in range(g - 1):
            a = y * g + x
            faces += [(a, a + 1, a + g + 1), (a, a + g + 1, a + g)]
    faces = np.array(faces, dtype=np.int32)
    u, v = np.meshgrid(np.linspace(0.0, 1.0, g), np.linspace(0.0, 1.0, g))
    u, v = u.ravel() ** grade, v.ravel()
    frames = []
    for f in range(t):
        k = 0.4 * f
        x = np.sin(k * u) / k if k else u
        z = (1 - np.cos(k * u)) / k if k else 0 * u
        frames.append(np.stack([x, v + 0.03 * f * u, z + 0.01 * f * v * v], axis=1))
    frames = np.array(frames, dtype=np.float32)
    fs, ps = [faces], [frames]
    for c in range(1, components):
        fs.append(faces + c * g * g)
        p = frames.copy()
        p[:, :, 0] += np.float32(1.5 * c) + np.float32(0.05) * np.arange(t, dtype=np.float32)[:, None]
        ps.append(p)
    return np.concatenate(fs), np.ascontiguousarray(np.concatenate(ps, axis=1))


def sections(data):
    """(offset, type, payload offset, length) of each section after the header."""
    out, p = [], 64
    while p + 12 <= len(data):
        (length,) = struct.unpack_from("<I", data, p + 4)
        out.append((p, data[p], p + 8, length))
        p += 12 + length
    return out


def recrc(data):
    """Rewrites the header crc and every section's crc."""
    b = bytearray(data)
    struct.pack_into("<I", b, 60, zlib.crc32(bytes(b[:60])))
    for at, _, _, length in sections(b):
        struct.pack_into("<I", b, at + 8 + length, zlib.crc32(bytes(b[at:at + 8 + length])))
    return bytes(b)


def outcome(data):
    """(error name or 'ok', frames decoded before it or -1, sha256 of the frames)."""
    try:
        dec = sac.Decoder(data, backend="cpu")
    except sac.errors.SacError as exc:
        return exc.name, -1, None
    frames = []
    try:
        for _ in range(dec.nframes):
            frames.append(dec.next_frame())
    except sac.errors.SacError as exc:
        return exc.name, len(frames), None
    try:  # after the last frame: the end of the stream, or the damage there
        dec.next_frame()
    except sac.errors.EndOfStreamError:
        pass
    except sac.errors.SacError as exc:
        return exc.name, len(frames), None
    return "ok", len(frames), hashlib.sha256(np.ascontiguousarray(frames, dtype="<f4").tobytes()).hexdigest()


def valid_streams():
    f, p = sheet(6, 5)
    yield "paper-sheet", f, p, dict(mode="paper", bases=8, bits=12)
    f2, p2 = sheet(5, 6, components=2)
    yield "paper-two-components-iframes", f2, p2, dict(mode="paper", bases=6, bits=10, iframe_period=3)
    yield "paper-nopolar-fixedwidth", f, p, dict(mode="paper", bases=5, bits=9, polar=False, entropy_coding=False,
                                                 frame0_bits=12)
    if "predictive" in getattr(sac.codec, "_MODES", {}):
        # decode_speed=0 (no cap) for the streams that were written while it was the
        # default (before libsac 1.3.0), so that this script writes them again byte for byte
        yield "predictive-sheet", f, p, dict(mode="predictive", decode_speed=0)
        yield "predictive-two-components-iframes", f2, p2, dict(mode="predictive", decode_speed=0, iframe_period=3)
        f3, p3 = sheet(5, 11)
        yield "predictive-gop4-iframes", f3, p3, dict(mode="predictive", decode_speed=0, gop=4, iframe_period=6)
        # format 1.3: an order-free stream, its faces rebuilt by the traversal coder
        yield "predictive-reorder-traversal", f2, p2, dict(mode="predictive", decode_speed=0, reorder=True)
        # format 1.4: the vertex order kept, the faces rebuilt by the traversal coder
        yield "predictive-reorder-faces", f2, p2, dict(mode="predictive", decode_speed=0, reorder="faces")
        # format 1.5: both orders kept as connectivity 3 (the numbering and the face order
        # scrambled, so that the triangle list costs more)
        f4, p4 = scrambled(f2, p2)
        yield "predictive-keep-orders", f4, p4, dict(mode="predictive", decode_speed=0)
        # format 1.6: frames that mix their further references in (P-frames with a chain of
        # past anchors behind their reference)
        f5, p5 = sheet(5, 25)
        yield "predictive-mixed", f5, p5, dict(mode="predictive", decode_speed=0, gop=4)
        # format 1.7: the vertex order "most decoded neighbours first" and the decoded
        # neighbours' weight (every stream above),
        # and four small components linked to the surface next to them
        f6, p6 = sheet(3, 9, components=5)
        yield "predictive-linked", f6, p6, dict(mode="predictive", decode_speed=0, gop=4)
        # format 1.9: each vertex's step from its edge lengths in frame 0 (a graded sheet, so
        # that the steps differ)
        f7, p7 = sheet(6, 9, grade=2)
        yield "predictive-vertex-steps", f7, p7, dict(mode="predictive", decode_speed=0, gop=4, vertex_steps=True)
        # format 2.0: the local fits' arithmetic (Horn's rotation), on a clip long enough that
        # its rounding reaches the decoded frames (test_format2.py decodes the frozen 2.0
        # stream as 1.9, to other frames)
        f8, p8 = sheet(7, 33, components=2)
        yield "predictive-arith", f8, p8, dict(mode="predictive", decode_speed=0, gop=8)
        # format 2.1: a speed level's fits toward the identity (values 4..7), beside the
        # rotation's
        yield "predictive-identity-fits", f8, p8, dict(mode="predictive", gop=8, decode_speed=3)
        # the default since libsac 1.3.0 (decode_speed 1: at most 4 mixed references, one
        # post-filter pass), and the fastest level (4: the fits toward the identity alone, the
        # ring's weights not by distance)
        yield "predictive-default", f8, p8, dict(mode="predictive", gop=8)
        yield "predictive-fastest", f8, p8, dict(mode="predictive", gop=8, decode_speed=4)


def scrambled(faces, frames, seed=3):
    """The same animation with the vertices renumbered and the faces shuffled and rotated."""
    rng = np.random.default_rng(seed)
    perm = rng.permutation(frames.shape[1])  # new index of each vertex
    inv = np.argsort(perm)
    f = perm[faces][rng.permutation(len(faces))]
    rot = rng.integers(0, 3, len(f))
    f = np.stack([f[np.arange(len(f)), (rot + k) % 3] for k in range(3)], axis=1).astype(np.int32)
    return f, np.ascontiguousarray(frames[:, inv])


def frozen_lines():
    """The manifest lines of the frozen (*-v1.0-* to *-v1.9-*, *-v2.0-*) streams, from the manifest as it is."""
    path = os.path.join(HERE, "MANIFEST.txt")
    if not os.path.exists(path):
        return []
    with open(path) as fh:
        frozen = ["-v1.%d-" % k for k in range(10)] + ["-v2.0-"]
        return [ln.rstrip("\n") for ln in fh if any(v in ln.split(" ")[0] for v in frozen)]


def as_version(data, major, minor):
    """data with its header saying format major.minor (the header's crc recomputed)."""
    b = bytearray(data)
    struct.pack_into("<HH", b, 8, major, minor)
    return recrc(bytes(b))


def damaged_predictive(base):
    """A grouped predictive stream cut inside its first B-frame: the frames before it decode."""
    secs = sections(base)
    bframes = [s for s in secs if s[1] == 6]
    yield "truncated-in-bframe", base[:bframes[0][2] + bframes[0][3] // 2]
    b = bytearray(base)
    b[bframes[0][2] + 4] = 8  # format 2.1: the first B-frame's fit byte, one past the last fit
    yield "fit-byte-out-of-range", recrc(bytes(b))
    grid = [s for s in secs if s[1] == 5][0]
    b = bytearray(base)
    b[grid[2] + 34] = 9  # format 1.3: an intra shift beyond 8
    yield "grid-intra-shift-out-of-range", recrc(bytes(b))
    b = bytearray(base)
    b[grid[2] + 35] = 4  # a connectivity coder that does not exist (3 is format 1.5's)
    yield "grid-unknown-connectivity-coder", recrc(bytes(b))

    b = bytearray(base)
    b[grid[2] + 36] = 2  # format 1.4: a residual coder that does not exist
    yield "grid-unknown-residual-coder", recrc(bytes(b))


def fit_bytes(data):
    """(frame, section type, fit byte offset) of each PFRAME (3) and BFRAME (6)."""
    return [(struct.unpack_from("<I", data, pay)[0], typ, pay + 4) for _, typ, pay, _ in sections(data) if typ in (3, 6)]


def damaged_identity_fits(base):
    """Format 2.1's fit values: 8 and above are refused; so are 4..7 in a stream that says 2.0."""
    fits = fit_bytes(base)
    first = next(at for _, _, at in fits if base[at] & 0x0F >= 4)
    b = bytearray(base)
    b[fits[0][2]] = (b[fits[0][2]] & 0x10) | 8
    yield "fit-byte-out-of-range-in-format-2.1", recrc(bytes(b))
    yield "identity-fit-in-format-2.0", as_version(base, 2, 0)
    assert first  # the identity fit that 2.0 refuses


def damaged_mixed(base):
    """Format 1.6: a leaf B-frame's fit byte claiming further references, and a GRID `more`
    byte beyond 16."""
    leaves = [(f, at) for f, typ, at in fit_bytes(base) if typ == 6 and f % 2 == 1]
    frame, at = leaves[0]
    b = bytearray(base)
    b[at] |= 0x10
    yield "fit-byte-mixes-without-references", recrc(bytes(b))
    grid = [s for s in sections(base) if s[1] == 5][0]
    b = bytearray(base)
    b[grid[2] + 37] = 17
    yield "grid-more-out-of-range", recrc(bytes(b))


def damaged_links(base, frozen16, frozen17):
    """Format 1.7: a GRID `plan` byte with a reserved bit, (from the frozen 1.7 stream) a 39-byte
    GRID in a stream that says 1.6, and (from the frozen 1.6 stream) a 38-byte GRID in one that
    says 1.5."""
    grid = [s for s in sections(base) if s[1] == 5][0]
    b = bytearray(base)
    b[grid[2] + 38] |= 0x20
    yield "grid-plan-reserved-bit", recrc(bytes(b))
    yield "grid-of-format-1.7-in-format-1.6", as_version(frozen17, 1, 6)
    yield "grid-of-format-1.6-in-format-1.5", as_version(frozen16, 1, 5)
    # format 2.0: GRID has every field (40 bytes)
    yield "grid-of-format-1.7-in-format-2.0", as_version(frozen17, 2, 0)


def damaged_filter(base):
    """Format 1.8: a FILTER strength beyond 16, a FILTER section that names another segment, one
    left out, a GRID `filter` byte of 4 and a 40-byte GRID in a stream that says 1.7."""
    secs = sections(base)
    fil = [s for s in secs if s[1] == 8]
    b = bytearray(base)
    b[fil[1][2] + 4] = 17  # the second segment's first frame
    yield "filter-strength-out-of-range", recrc(bytes(b))
    b = bytearray(base)
    struct.pack_into("<I", b, fil[1][2], 99)
    yield "filter-of-another-segment", recrc(bytes(b))
    at, _, pay, length = fil[1]
    yield "filter-section-missing", base[:at] + base[pay + length + 4:]
    grid = [s for s in secs if s[1] == 5][0]
    b = bytearray(base)
    b[grid[2] + 39] = 4  # passes: 0..3
    yield "grid-filter-out-of-range", recrc(bytes(b))
    yield "grid-of-format-1.8-in-format-1.7", as_version(base, 1, 7)


def damaged_vertex_steps(base):
    """Format 1.9: the plan byte's vertex steps (0x10) in a stream that says 1.8."""
    yield "grid-vertex-steps-in-format-1.8", as_version(base, 1, 8)


def damaged_keep_orders(base):
    """A valid connectivity-3 stream that says it is format 1.4, which has no connectivity 3."""
    yield "connectivity-3-in-format-1.4", as_version(base, 1, 4)


def damaged(base):
    """(name, bytes) of streams that must fail, derived from a valid paper-mode stream."""
    secs = sections(base)
    pframes = [s for s in secs if s[1] == 3]
    mesh = [s for s in secs if s[1] == 1][0]
    b = bytearray(base)
    b[1] ^= 0x20  # 'S' -> 's'
    yield "magic", bytes(b)
    yield "newer-major-version", as_version(base, 3, 0)
    yield "newer-minor-version", as_version(base, 2, 2)
    yield "minor-version-1.x-never-had", as_version(base, 1, 10)
    b = bytearray(base)
    b[12 + 8] ^= 0x01  # nframes, crc left as it was
    yield "header-crc", bytes(b)
    b = bytearray(base)
    b[mesh[2] + 30] ^= 0x10
    yield "section-crc-mesh", bytes(b)
    at, _, pay, length = pframes[1]
    b = bytearray(base)
    b[pay + length // 2] ^= 0x04
    yield "section-crc-pframe2", bytes(b)
    yield "truncated-header", base[:40]
    yield "truncated-in-pframe3", base[:pframes[2][2] + pframes[2][3] // 2]
    yield "truncated-before-end", base[:secs[-1][0]]
    yield "trailing-garbage", base + b"\x00garbage"
    b = bytearray(base)
    b[12 + 13] |= 0x04  # flags bit 2
    yield "reserved-flag-bit", recrc(bytes(b))
    b = bytearray(base)
    b[12 + 40] = 1  # a reserved header byte
    yield "reserved-header-byte", recrc(bytes(b))
    b = bytearray(base)
    b[pframes[0][0] + 2] = 1  # a reserved byte of the first P-frame's framing
    yield "reserved-section-byte", recrc(bytes(b))
    b = bytearray(base)
    b[pframes[0][0]] = 9  # an unknown section type
    yield "unknown-section-type", recrc(bytes(b))
    # counts the stream cannot hold: refused before anything of that size is allocated
    b = bytearray(base)
    struct.pack_into("<I", b, 12 + 0, 0x7FFFFFFF)
    yield "vertex-count-beyond-the-mesh-section", recrc(bytes(b))
    b = bytearray(base)
    struct.pack_into("<I", b, 12 + 0, 1000 * mesh[3])  # within the cap: the mesh data runs out
    yield "vertex-count-inflated", recrc(bytes(b))
    b = bytearray(base)
    struct.pack_into("<I", b, 12 + 8, 0x40000000)
    yield "frame-count-beyond-the-stream", recrc(bytes(b))
    b = bytearray(base)
    struct.pack_into("<I", b, secs[-1][2], 99)  # END repeats another frame count
    yield "end-frame-count", recrc(bytes(b))
    # a corrupt range-coded block behind a valid crc: the first damage (in a fixed search
    # order) that the range decoder itself reports as corrupt
    at, _, pay, length = pframes[1]
    block = pay + 4 + 72  # after the frame index and the 9 (min, max) pairs
    for i in range(block, pay + length):
        for bit in range(8):
            b = bytearray(base)
            b[i] ^= 1 << bit
            cand = recrc(bytes(b))
            if outcome(cand)[:2] == ("SAC_ERROR_CORRUPT_STREAM", 2):
                yield "corrupt-rangecoded-pframe2", cand
                return
    raise SystemExit("no corrupting damage found")


def main():
    lines = ["# Golden streams (tests/golden/make_golden.py; checked by tests/c/test_golden.c).",
             "# file expect frames sha256: expect is ok or the sac_error name; frames: how many decode",
             "# before it (-1: sac_decoder_create refuses the stream; = nframes: the damage is after",
             "# the last frame); sha256 of the decoded float32 frames (little-endian, frame-major)."]
    base = None
    lines += frozen_lines()
    grouped = keep = mixed = linked = vsteps = identity = None
    for name, faces, frames, opts in valid_streams():
        res = sac.encode_with_details(faces, frames, backend="cpu", **opts)
        _, dec = sac.decode(res.data, backend="cpu")
        assert np.array_equal(dec.view(np.uint32), res.reconstruction.view(np.uint32)), name
        got = outcome(res.data)
        assert got[0] == "ok" and got[1] == len(frames), (name, got)
        fn = name + ".sac"
        with open(os.path.join(HERE, fn), "wb") as fh:
            fh.write(res.data)
        lines.append("%s ok %d %s" % (fn, got[1], got[2]))
        print("%-40s %5d bytes  ok, %d frames" % (fn, len(res.data), got[1]))
        if base is None:
            base = res.data
        if name == "predictive-gop4-iframes":
            grouped = res.data
        if name == "predictive-keep-orders":
            assert sac.info(res.data)["connectivity"] == 3, name
            assert np.array_equal(sac.decode(res.data, backend="cpu")[0], faces), name
            keep = res.data
        if name == "predictive-mixed":
            assert sac.info(res.data)["mixed_refs"] == 8, name
            assert any(res.data[at] & 0x10 for _, _, at in fit_bytes(res.data)), name
            mixed = res.data
        version = (2, 1) if name.startswith("predictive-") else (2, 0)  # the predictive mode's fits toward the identity
        assert (sac.info(res.data)["version_major"], sac.info(res.data)["version_minor"]) == version, name
        if name == "predictive-identity-fits":
            assert any(res.data[at] & 0x0F >= 4 for _, _, at in fit_bytes(res.data)), name
            identity = res.data
        if name == "predictive-default":
            assert sac.info(res.data)["mixed_refs"] == 4, name
        if name == "predictive-fastest":
            assert sac.info(res.data)["distance_weight"] == 0 and sac.info(res.data)["mixed_refs"] == 0, name
            assert all(4 <= res.data[at] < 8 for _, _, at in fit_bytes(res.data)), name
        if name.startswith("predictive-"):
            passes = {"predictive-identity-fits": 0, "predictive-fastest": 0, "predictive-default": 1}.get(name, 2)
            assert sac.info(res.data)["temporal_filter"] == passes, name
            assert sac.info(res.data)["vertex_steps"] == (name == "predictive-vertex-steps"), name
        if name == "predictive-vertex-steps":
            vsteps = res.data
        if name == "predictive-linked":
            info = sac.info(res.data)
            assert info["component_links"] == 1 and info["coding_order"] == 1 and info["near_weight"] == 1 and info["distance_weight"] == 1, name
            assert info["ncomponents"] == 5, name
            linked = res.data
    bad = list(damaged(base)) + (list(damaged_predictive(grouped)) if grouped else [])
    if keep:  # the frozen 1.5 stream: its 37-byte GRID is one a 1.4 stream may have
        with open(os.path.join(HERE, "predictive-v1.5-keep-orders.sac"), "rb") as fh:
            bad += list(damaged_keep_orders(fh.read()))
    bad += list(damaged_mixed(mixed)) if mixed else []
    if linked:
        with open(os.path.join(HERE, "predictive-v1.6-mixed.sac"), "rb") as fh16, \
                open(os.path.join(HERE, "predictive-v1.7-linked.sac"), "rb") as fh17:
            bad += list(damaged_links(linked, fh16.read(), fh17.read()))
    bad += list(damaged_filter(grouped)) if grouped else []
    bad += list(damaged_vertex_steps(vsteps)) if vsteps else []
    bad += list(damaged_identity_fits(identity)) if identity else []
    for name, data in bad:
        code, nok, _ = outcome(data)
        assert code != "ok", name
        fn = "bad-" + name + ".sac"
        with open(os.path.join(HERE, fn), "wb") as fh:
            fh.write(data)
        lines.append("%s %s %d -" % (fn, code, nok))
        print("%-40s %5d bytes  %s after %d frames" % (fn, len(data), code, nok))
    with open(os.path.join(HERE, "MANIFEST.txt"), "w") as fh:
        fh.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
