"""Format 1.6's mixed references (libsac/src/predictive/predict.c, predict_mix): a P-frame, or a
B-frame some frame refers to, may predict each vertex from a mix of its reference and the
anchors before it, the mix fitted by the decoder to the vertex's decoded neighbourhood; the
frame's fit byte says whether it does (0x10), GRID's last byte how many past anchors it may
use."""
import numpy as np
import pytest

import sac
from conftest import check_every_prefix, grid_sheet, stream_recrc, stream_sections

INTER = (3, 6)  # PFRAME, BFRAME
MIX = 0x10


def periodic_sheet(g=24, t=60):
    """A sheet that bends back and forth (period 11 frames, not a multiple of any group size)
    while it shears (period 7) and drifts: the poses come back, never at a reference's distance."""
    faces, u, v = grid_sheet(g)
    frames = []
    for f in range(t):
        k = 2.5 * np.sin(2 * np.pi * f / 11) + 0.01
        frames.append(np.stack([np.sin(k * u) / k + 0.02 * f, v + 0.1 * np.sin(2 * np.pi * f / 7) * u * u,
                                (1 - np.cos(k * u)) / k], axis=1))
    return faces, np.array(frames, dtype=np.float32)


@pytest.fixture(scope="module")
def sheet():
    return periodic_sheet()


def flagged(data):
    """{frame: fit byte} of every PFRAME and BFRAME."""
    out = {}
    for at, typ, _ in stream_sections(data):
        if typ in INTER:
            out[int.from_bytes(data[at + 8:at + 12], "little")] = data[at + 12]
    return out


def test_a_motion_that_comes_back_costs_far_less_when_frames_mix_past_anchors(sheet):
    faces, frames = sheet
    mixed = sac.encode_with_details(faces, frames, step=0.02, decode_speed=0, backend="cpu")  # level 0: up to 8 past anchors
    plain = sac.encode_with_details(faces, frames, step=0.02, mixed_refs=0, decode_speed=0, backend="cpu")
    # measured: 5303 bytes against 8021, STED 0.0093 against 0.0104, KG 0.81 % against 0.84 %
    assert len(mixed.data) < 0.8 * len(plain.data), (len(mixed.data), len(plain.data))
    assert sac.sted(faces, frames, mixed.reconstruction) <= 1.05 * sac.sted(faces, frames, plain.reconstruction)
    assert sac.info(mixed.data)["mixed_refs"] == 8 and sac.info(plain.data)["mixed_refs"] == 0
    fits = flagged(mixed.data)
    assert any(b & MIX for b in fits.values())
    # frames whose references are both their neighbours (the odd ones of a full group) have
    # no further references
    gop, full = sac.info(mixed.data)["gop"], (len(frames) - 1) // 8 * 8
    assert gop == 8 and not any(b & MIX for f, b in fits.items() if f % 2 and f < full), fits
    assert not any(b & MIX for b in flagged(plain.data).values())
    for res in (mixed, plain):
        _, dec = sac.decode(res.data, backend="cpu")
        assert np.array_equal(dec, res.reconstruction)


def test_seeking_decodes_the_frames_playback_does(sheet):
    # the decoder rebuilds its history of past anchors from the I-frame before the target
    faces, frames = sheet
    res = sac.encode_with_details(faces, frames, step=0.03, iframe_period=24, gop=4, backend="cpu")
    assert any(b & MIX for f, b in flagged(res.data).items() if f > 24)
    d = sac.Decoder(res.data, backend="cpu")
    for f in (59, 3, 30, 47, 24, 25, 12, 58, 0, 36):
        d.seek(f)
        assert np.array_equal(d.next_frame(), res.reconstruction[f]), f
    d.close()


def test_every_prefix_of_a_mixed_stream_fails_cleanly_or_decodes_exactly(sheet):
    faces, frames = sheet
    res = sac.encode_with_details(faces, frames[:30], step=0.03, gop=4, backend="cpu")
    assert any(b & MIX for b in flagged(res.data).values())
    check_every_prefix(res.data, res.reconstruction, cuts=200)


def test_fewer_references_hold_the_decoder_to_them(sheet):
    faces, frames = sheet
    two = sac.encode_with_details(faces, frames[:40], step=0.02, mixed_refs=2, backend="cpu")
    assert sac.info(two.data)["mixed_refs"] == 2
    _, dec = sac.decode(two.data, backend="cpu")
    assert np.array_equal(dec, two.reconstruction)
    # GRID's byte is the decoder's bound: a stream that claims fewer than the encoder used
    # decodes to other frames (or fails), never reads a frame it does not hold
    at, typ, length = stream_sections(two.data)[0]
    assert typ == 5 and length == 40  # formats 1.8 and 1.9
    b = bytearray(two.data)
    b[at + 8 + 37] = 1
    stream_recrc(b, at, length)
    try:
        _, other = sac.decode(bytes(b), backend="cpu")
        assert not np.array_equal(other, two.reconstruction)
    except sac.SacError:
        pass


@pytest.mark.parametrize("bad", [-1, 17, 2.5, True])
def test_mixed_refs_out_of_range_is_refused(sheet, bad):
    faces, frames = sheet
    with pytest.raises(ValueError, match="mixed_refs"):
        sac.encode(faces, frames[:3], mixed_refs=bad, backend="cpu")
