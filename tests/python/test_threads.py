"""Decoding on the context's threads (sac.Context(threads=), sac.decode / sac.Decoder
threads=, Decoder.decode_range, `sac decode --threads`): every frame bit-identical to one
thread with 2 and 7 threads, on the bundled sample and a generated sheet, with the temporal
filter on and off and mixed references on, whole-stream, frame by frame and in ranges with
random seeks between them; the arguments' errors."""
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import sac

from conftest import make_animation

SAMPLE = pathlib.Path(sac.__file__).resolve().parent / "data" / "cloth_vellum_drape.npz"


def _bits(a):
    return np.ascontiguousarray(a).view(np.uint32)


@pytest.fixture(scope="module")
def streams():
    """name -> stream: the sample's first 20 frames and a generated sheet, each with the
    temporal filter on and off (mixed references on: the encoder's default)."""
    with np.load(SAMPLE) as z:
        cloth = (np.ascontiguousarray(z["faces"], dtype=np.int32), np.ascontiguousarray(z["frames"][:20], dtype=np.float32))
    sheet = make_animation(nx=16, ny=12, t=30, seed=3)
    out = {}
    for name, (faces, frames) in (("cloth", cloth), ("sheet", sheet)):
        for filt in (True, False):
            out["%s-filter-%s" % (name, filt)] = sac.encode(faces, frames, step=0.05, temporal_filter=filt, backend="cpu")
    return out


@pytest.mark.parametrize("name", ["cloth-filter-True", "cloth-filter-False", "sheet-filter-True", "sheet-filter-False"])
def test_every_thread_count_decodes_the_same_bits(streams, name):
    data = streams[name]
    assert sac.info(data)["mixed_refs"] > 0
    faces1, ref = sac.decode(data, threads=1, backend="cpu")
    rng = np.random.default_rng(7)
    t = len(ref)
    for threads in (2, 7):
        faces, frames = sac.decode(data, threads=threads, backend="cpu")
        assert np.array_equal(faces, faces1)
        assert np.array_equal(_bits(frames), _bits(ref)), "%s: sac.decode on %d threads differs" % (name, threads)
        with sac.Context("cpu", threads=threads) as ctx:
            dec = sac.Decoder(data, context=ctx)
            for _ in range(8):
                first = int(rng.integers(0, t))
                count = int(rng.integers(1, t - first + 1))
                got = dec.decode_range(first, count)
                assert got.shape == (count, ref.shape[1], 3) and got.dtype == np.float32
                assert np.array_equal(_bits(got), _bits(ref[first:first + count])), (threads, first, count)
                assert dec.position == first + count
                g = int(rng.integers(0, t))
                dec.seek(g)
                assert np.array_equal(_bits(dec.next_frame()), _bits(ref[g])), (threads, g)
            dec.close()


def test_range_arguments(streams):
    data = streams["sheet-filter-True"]
    dec = sac.Decoder(data, threads=2, backend="cpu")
    t, n = dec.nframes, dec.nverts
    with pytest.raises(ValueError):
        dec.decode_range(0, 0)
    with pytest.raises(ValueError):
        dec.decode_range(t - 1, 2)
    with pytest.raises(ValueError):
        dec.decode_range(-1, 1)
    with pytest.raises(ValueError):
        dec.decode_range(0, 2, out=np.empty((2, n, 3), np.float64))
    out = np.empty((3, n, 3), np.float32)
    assert dec.decode_range(2, 3, out=out) is out


def test_thread_arguments(streams):
    data = streams["sheet-filter-False"]
    with pytest.raises(TypeError):
        sac.Context("cpu", threads="2")
    with pytest.raises(ValueError):
        sac.Context("cpu", threads=-1)
    with sac.Context("cpu", threads=1) as ctx, pytest.raises(ValueError, match="context"):
        sac.Decoder(data, context=ctx, threads=2)
    # larger requests are capped by the library, not refused
    _, frames = sac.decode(data, threads=1000, backend="cpu")
    assert np.array_equal(_bits(frames), _bits(sac.decode(data, threads=1, backend="cpu")[1]))


def test_cli_threads(streams, tmp_path):
    data = streams["sheet-filter-True"]
    src = tmp_path / "in.sac"
    src.write_bytes(data)
    ref = sac.decode(data, threads=1, backend="cpu")[1]
    for threads in ("1", "3"):
        out = tmp_path / ("out%s.npz" % threads)
        subprocess.run([sys.executable, "-m", "sac", "decode", str(src), str(out), "--threads", threads, "--quiet",
                        "--backend", "cpu"], check=True)
        with np.load(out) as z:
            assert np.array_equal(_bits(z["frames"]), _bits(ref))


def _outcome(data, threads):
    """Every frame's bits up to the first error, and its name (None: none), on threads threads."""
    frames, err = [], None
    try:
        dec = sac.Decoder(data, threads=threads, backend="cpu")
        for _ in range(dec.nframes):
            frames.append(dec.next_frame().tobytes())
        dec.close()
    except sac.SacError as e:
        err = e.name
    return frames, err


def test_a_frame_damaged_behind_its_checksum_ends_alike_on_every_thread_count(streams):
    """Bytes flipped inside an inter-coded frame's residuals with the section's crc made good
    again, so that only its decoding can tell (a B-frame, or the next group's anchor, which
    more threads decode beside the group's B-frames): the stream must end where and as it
    does on one thread, with the same frames before."""
    from conftest import stream_recrc, stream_sections
    data = streams["sheet-filter-True"]
    inter = [(at, typ, length) for at, typ, length in stream_sections(data) if typ in (3, 6) and length > 40]
    rng = np.random.default_rng(11)
    ended = 0
    for at, typ, length in inter[1:12]:
        b = bytearray(data)
        for _ in range(3):
            b[at + 8 + int(rng.integers(8, length))] ^= int(rng.integers(1, 256))
        stream_recrc(b, at, length)
        one = _outcome(bytes(b), 1)
        ended += one[1] is not None
        for threads in (2, 7):
            assert _outcome(bytes(b), threads) == one, (at, typ, threads)
    assert ended >= 3  # most flips end the stream at their frame
