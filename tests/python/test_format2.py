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


def test_the_encoder_writes_format_2_1_and_the_paper_mode_2_0(small_anim):
    faces, frames = small_anim
    for mode, version in (("predictive", (2, 1)), ("paper", (2, 0))):
        info = sac.info(sac.encode(faces, frames, mode=mode, backend="cpu", **({"bases": 8} if mode == "paper" else {})))
        assert (info["version_major"], info["version_minor"]) == version, mode


def fit_values(data):
    """The fit byte's fit (bits 0-3) of every PFRAME and BFRAME section."""
    from conftest import stream_sections
    return [data[off + 8 + 4] & 0x0F for off, typ, _ in stream_sections(data) if typ in (3, 6)]  # after type, reserved, length: the frame, then the fit byte


@pytest.mark.parametrize("level", [0, 1, 3])
def test_every_level_writes_format_2_1_with_fits_toward_the_identity(anim_factory, level):
    """The encoder chooses the fits toward the identity (values 4..7) beside the rotation's:
    the stream says 2.1, uses them, and decodes to the encoder's reconstruction on 1 and 3
    threads."""
    faces, frames = anim_factory(nx=12, ny=9, t=24, seed=4)
    res = sac.encode_with_details(faces, frames, backend="cpu", decode_speed=level, step=0.02)
    info = sac.info(res.data)
    assert (info["version_major"], info["version_minor"]) == (2, 1)
    fits = fit_values(res.data)
    assert any(f >= 4 for f in fits) and all(f < 8 for f in fits), fits
    for threads in (1, 3):
        _, dec = sac.decode(res.data, backend="cpu", threads=threads)
        assert np.array_equal(dec, res.reconstruction)


def test_format_2_1_golden_streams():
    """The 2.1 golden stream decodes to its recorded frames; the same stream saying 2.0
    (whose decoders refuse fit values past 3), or a fit value of 8, is refused."""
    m = manifest()
    _, dec = sac.decode((GOLDEN / "predictive-identity-fits.sac").read_bytes(), backend="cpu")
    assert digest(dec) == m["predictive-identity-fits.sac"][1]
    for bad in ("bad-identity-fit-in-format-2.0.sac", "bad-fit-byte-out-of-range-in-format-2.1.sac"):
        with pytest.raises(sac.CorruptStreamError, match="local fit"):
            sac.decode((GOLDEN / bad).read_bytes(), backend="cpu")


def test_the_major_version_picks_the_arithmetic_of_the_local_fits():
    data = (GOLDEN / "predictive-v2.0-arith.sac").read_bytes()  # no fit toward the identity, which 1.x refuses
    want = manifest()["predictive-v2.0-arith.sac"][1]
    _, v2 = sac.decode(data, backend="cpu")
    assert digest(v2) == want
    _, v1 = sac.decode(as_version(data, 1, 9), backend="cpu")
    assert digest(v1) != want
    # the arithmetics agree to rounding: the frames differ by far less than the grid step
    assert 0 < np.abs(v1 - v2).max() < 1e-5


@pytest.mark.parametrize("major, minor", [(1, 10), (2, 2), (3, 0), (0, 9)])
def test_versions_this_decoder_does_not_read_are_refused_by_number(major, minor):
    data = (GOLDEN / "predictive-sheet.sac").read_bytes()
    with pytest.raises(sac.UnsupportedVersionError, match="stream format %d.%d" % (major, minor)):
        sac.decode(as_version(data, major, minor))
