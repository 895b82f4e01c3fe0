"""Format 1.4's residual coder (GRID's coder byte, predictive/predict.c): the adaptive models
carry on from frame to frame (one set along the anchor chain, one within each segment's
B-frames) and each residual's sign has a context of its own. Seeking must reach every frame
with the encoder's model state; the 1.3 coder stays decodable."""
import pathlib

import numpy as np
import pytest

import sac
from conftest import stream_recrc, stream_sections

ROOT = pathlib.Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "python" / "sac" / "data" / "cloth_vellum_drape.npz"
GOLDEN = ROOT / "tests" / "golden"


@pytest.fixture(scope="module")
def sample():
    return sac.load(SAMPLE)


def coder_byte_set(data, value):
    """The stream with GRID's coder byte (payload offset 36) set to value, its crc made right."""
    at, typ, length = stream_sections(data)[0]
    assert typ == 5 and length == 40  # formats 1.8 and 1.9
    b = bytearray(data)
    b[at + 8 + 36] = value
    stream_recrc(b, at, length)
    return bytes(b)


def test_new_streams_use_coder_1_and_frozen_1_3_streams_coder_0(sample):
    faces, frames = sample
    data = sac.encode(faces, frames[:6], backend="cpu")
    assert sac.info(data)["residual_coder"] == 1
    assert (sac.info(data)["version_major"], sac.info(data)["version_minor"]) == (2, 1)
    old = (GOLDEN / "predictive-v1.3-gop4-iframes.sac").read_bytes()
    assert sac.info(old)["residual_coder"] == 0
    # the stream's format version, not the decoder's
    assert sac.info(old)["version_minor"] == 3
    assert sac.info((GOLDEN / "predictive-v1.0-sheet.sac").read_bytes())["version_minor"] == 0
    sac.decode(old, backend="cpu")  # decodes (test_golden.c checks its frames' hash)


def test_the_coder_byte_is_honoured(sample):
    # the same residual bits read with the 1.3 coder are other numbers: the frames differ (or
    # the range decoder notices), and nothing crashes
    faces, frames = sample
    res = sac.encode_with_details(faces, frames[:12], step=0.03, backend="cpu")
    other = coder_byte_set(res.data, 0)
    try:
        _, dec = sac.decode(other, backend="cpu")
    except sac.CorruptStreamError:
        return
    assert not np.array_equal(dec, res.reconstruction)


@pytest.mark.parametrize("gop,iframe_period", [(4, 0), (8, 10), (3, 7)])
def test_seeking_backwards_and_forwards_reaches_the_encoders_frames(sample, gop, iframe_period):
    # every frame after every other: the decoder re-walks the anchor chain and the segments,
    # so each frame is decoded from the model state the encoder coded it with
    faces, frames = sample
    res = sac.encode_with_details(faces, frames[:25], gop=gop, iframe_period=iframe_period, step=0.03, backend="cpu")
    d = sac.Decoder(res.data, backend="cpu")
    for f in list(range(24, -1, -3)) + list(range(1, 25, 2)):
        d.seek(f)
        assert np.array_equal(d.next_frame(), res.reconstruction[f]), f
    d.close()

