"""Format 2.0: what the encoder writes, and that a stream's major version picks the local fits'
arithmetic (doc/format.md, "Local fits"): the golden 2.0 stream decodes to other frames where
its header says 1.9, and the frozen 1.x streams keep their own (tests/c/test_golden.c checks
their hashes)."""
import hashlib
import pathlib
import struct
import zlib

import numpy as np
import pytest

import sac

GOLDEN = pathlib.Path(__file__).resolve().parents[1] / "golden"


def as_version(data, major, minor):
    b = bytearray(data)
    struct.pack_into("<HH", b, 8, major, minor)
    struct.pack_into("<I", b, 60, zlib.crc32(bytes(b[:60])))
    return bytes(b)


def digest(frames):
    return hashlib.sha256(np.ascontiguousarray(frames, dtype="<f4").tobytes()).hexdigest()


def manifest():
    out = {}
    for line in (GOLDEN / "MANIFEST.txt").read_text().splitlines():
        if line and not line.startswith("#"):
            name, expect, _, sha = line.split(" ")
            out[name] = (expect, sha)
    return out


def test_the_encoder_writes_format_2_0(small_anim):
    faces, frames = small_anim
    for mode in ("predictive", "paper"):
        info = sac.info(sac.encode(faces, frames, mode=mode, backend="cpu", **({"bases": 8} if mode == "paper" else {})))
        assert (info["version_major"], info["version_minor"]) == (2, 0), mode


def test_the_major_version_picks_the_arithmetic_of_the_local_fits():
    data = (GOLDEN / "predictive-arith.sac").read_bytes()
    want = manifest()["predictive-arith.sac"][1]
    _, v2 = sac.decode(data, backend="cpu")
    assert digest(v2) == want
    _, v1 = sac.decode(as_version(data, 1, 9), backend="cpu")
    assert digest(v1) != want
    # the arithmetics agree to rounding: the frames differ by far less than the grid step
    assert 0 < np.abs(v1 - v2).max() < 1e-5


@pytest.mark.parametrize("major, minor", [(1, 10), (2, 1), (3, 0), (0, 9)])
def test_versions_this_decoder_does_not_read_are_refused_by_number(major, minor):
    data = (GOLDEN / "predictive-sheet.sac").read_bytes()
    with pytest.raises(sac.UnsupportedVersionError, match="stream format %d.%d" % (major, minor)):
        sac.decode(as_version(data, major, minor))
