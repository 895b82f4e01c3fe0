#!/usr/bin/env python3
"""Writes the seed corpus of the fuzz targets (deterministic; run from the repository root).

    SAC_LIBRARY=build/libsac/libsac.so PYTHONPATH=python python3 fuzz/make_corpus.py [OUT]

OUT (default fuzz/corpus) gets decode/: small real streams, one per coding option (both
modes, I-frames, polar off, entropy coding off, two components, one frame, coarse
quantization), and roundtrip/: a few byte strings that choose a grid, a fan and two
components for fuzz_roundtrip.c. Seeds are named seed-*, so they never clash with the
regression inputs (crash-*, named by libFuzzer) committed next to them. The seed-v1.3-* and
seed-v1.4-* streams were written by libsac 0.4.0 and 0.5.0 and are kept as they are;
seed-predictive-identity-fits, -default and -fastest are copies of the golden streams of
those names (tests/golden: a speed level's fits toward the identity, the default level, level
4).
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "python"))
import sac  # noqa: E402


def grid(g, frames, twist=0.3, components=1, grade=1):
    """A g x g sheet bending over frames, and optionally shifted copies (components); grade > 1
    spaces its columns as u ** grade."""
    faces = []
    for y in range(g - 1):
        for x in range(g - 1):
            a = y * g + x
            faces += [(a, a + 1, a + g + 1), (a, a + g + 1, a + g)]
    faces = np.array(faces, dtype=np.int32)
    u, v = np.meshgrid(np.linspace(0, 1, g), np.linspace(0, 1, g))
    u, v = u.ravel() ** grade, v.ravel()
    out = []
    for f in range(frames):
        k = twist * f
        x = np.sin(k * u) / k if k else u
        z = (1 - np.cos(k * u)) / k if k else 0 * u
        out.append(np.stack([x, v + 0.02 * f * u, z], axis=1))
    frames_ = np.array(out, dtype=np.float32)
    n = g * g
    allf, allp = [faces], [frames_]
    for c in range(1, components):
        allf.append(faces + c * n)
        allp.append(frames_ + np.float32(1.5 * c))
    return np.concatenate(allf), np.concatenate(allp, axis=1)


def modes():
    try:
        return sorted(sac.codec._MODES)
    except AttributeError:
        return ["paper"]


def streams():
    f, p = grid(5, 4)
    yield "paper", sac.encode(f, p, bases=6, bits=12, mode="paper")
    yield "paper-iframes", sac.encode(f, p, bases=6, bits=10, iframe_period=2, mode="paper")
    yield "paper-nopolar", sac.encode(f, p, bases=5, bits=10, polar=False, mode="paper")
    yield "paper-fixedwidth", sac.encode(f, p, bases=5, bits=8, entropy_coding=False, mode="paper")
    yield "paper-coarse", sac.encode(f, p, bases=3, bits=3, frame0_bits=4, mode="paper")
    f1, p1 = grid(4, 1)
    yield "paper-oneframe", sac.encode(f1, p1, bases=4, mode="paper")
    f2, p2 = grid(4, 3, components=2)
    yield "paper-twocomponents", sac.encode(f2, p2, bases=6, bits=10, iframe_period=2, mode="paper")
    if "predictive" in modes():
        yield "predictive", sac.encode(f, p, mode="predictive")
        yield "predictive-iframes", sac.encode(f2, p2, mode="predictive", iframe_period=2)
        yield "predictive-p-only", sac.encode(f, p, mode="predictive", gop=1)
        f3, p3 = grid(4, 9)
        yield "predictive-gop4-iframes", sac.encode(f3, p3, mode="predictive", gop=4, iframe_period=6)
        yield "predictive-reorder-traversal", sac.encode(f2, p2, mode="predictive", reorder=True, iframe_period=2)
        yield "predictive-reorder-faces", sac.encode(f2, p2, mode="predictive", reorder="faces", gop=2)
        # format 1.5: both orders kept as connectivity 3 (numbering and face order scrambled)
        rng = np.random.default_rng(1)
        perm = rng.permutation(p2.shape[1])
        f4 = perm[f2][rng.permutation(len(f2))][:, [1, 2, 0]].astype(np.int32)
        p4 = np.ascontiguousarray(p2[:, np.argsort(perm)])
        data = sac.encode(f4, p4, mode="predictive", gop=2)
        assert sac.info(data)["connectivity"] == 3
        yield "predictive-keep-orders", data
        # format 1.9: each vertex's step from its edge lengths in frame 0 (a graded sheet)
        f5, p5 = grid(5, 5, grade=2)
        data = sac.encode(f5, p5, mode="predictive", gop=2, vertex_steps=True)
        assert sac.info(data)["vertex_steps"] == 1
        yield "predictive-vertex-steps", data


ROUNDTRIP = {
    # shape, s1, s2, frames, bases, bits, frame0_bits, iframe, flags, amplitude, then perturbations
    "grid": bytes([0, 3, 2, 3, 4, 12, 12, 0, 3, 40]) + bytes(range(0, 250, 7)),
    "grid-iframes-nopolar": bytes([4, 2, 3, 4, 3, 8, 10, 2, 2, 80]) + bytes(range(3, 250, 11)),
    "fan-closed": bytes([1, 5, 1, 3, 3, 16, 16, 0, 3, 30]) + bytes(range(5, 200, 3)),
    "fan-open-twocomponents": bytes([3, 4, 0, 2, 4, 10, 14, 0, 1, 60]) + bytes(range(1, 255, 5)),
    "predictive": bytes([0, 2, 2, 3, 3, 12, 12, 2, 8 | 3 | 0x50, 40]) + bytes(range(0, 250, 9)),
}


def main():
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join("fuzz", "corpus")
    for sub in ("decode", "roundtrip"):
        os.makedirs(os.path.join(out, sub), exist_ok=True)
    total = 0
    for name, data in streams():
        with open(os.path.join(out, "decode", "seed-%s.sac" % name), "wb") as fh:
            fh.write(data)
        total += len(data)
        print("decode/seed-%s.sac: %d bytes" % (name, len(data)))
    golden = os.path.join(os.path.dirname(os.path.abspath(__file__)), os.pardir, "tests", "golden")
    for name in ("identity-fits", "default", "fastest"):
        with open(os.path.join(golden, "predictive-%s.sac" % name), "rb") as fh:
            data = fh.read()
        with open(os.path.join(out, "decode", "seed-predictive-%s.sac" % name), "wb") as fh:
            fh.write(data)
        total += len(data)
        print("decode/seed-predictive-%s.sac: %d bytes (golden)" % (name, len(data)))
    for name, data in ROUNDTRIP.items():
        with open(os.path.join(out, "roundtrip", "seed-%s" % name), "wb") as fh:
            fh.write(data)
        total += len(data)
    print("%d bytes in all" % total)


if __name__ == "__main__":
    main()
