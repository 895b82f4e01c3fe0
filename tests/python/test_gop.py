"""The predictive mode's frame structure (libsac/src/predictive/gop.c): B-frames between every
gop-th frame, coded after the anchor that follows them. Decoding is checked against the
encoder's own reconstruction, in order, by seeking, and on every prefix of a stream."""
import pathlib

import numpy as np
import pytest

import sac
from conftest import check_every_prefix, stream_recrc, stream_sections

ROOT = pathlib.Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "python" / "sac" / "data" / "cloth_vellum_drape.npz"


@pytest.fixture(scope="module")
def sample():
    return sac.load(SAMPLE)


@pytest.mark.parametrize("gop,iframe_period", [(1, 0), (2, 0), (3, 5), (8, 0), (8, 6), (64, 0), (4, 4)])
def test_every_structure_decodes_to_the_encoders_reconstruction(sample, gop, iframe_period):
    faces, frames = sample
    res = sac.encode_with_details(faces, frames[:17], gop=gop, iframe_period=iframe_period, step=0.03, backend="cpu")
    assert sac.info(res.data)["gop"] == gop
    _, dec = sac.decode(res.data, backend="cpu")
    assert np.array_equal(dec, res.reconstruction)
    # random access: any order of seeks gives the same frames
    d = sac.Decoder(res.data, backend="cpu")
    for f in np.random.default_rng(gop * 31 + iframe_period).permutation(17):
        d.seek(int(f))
        assert np.array_equal(d.next_frame(), res.reconstruction[f]), f
    d.close()


def test_b_frames_cost_fewer_bits_at_the_same_sted(sample):
    # measured on the whole sample at STED 0.02: gop 1 2.1 bpvf, gop 8 1.6 bpvf
    faces, frames = sample
    p_only = sac.encode_with_details(faces, frames, gop=1, target_sted=0.02, backend="cpu")
    grouped = sac.encode_with_details(faces, frames, gop=8, target_sted=0.02, backend="cpu")
    assert sac.sted(faces, frames, grouped.reconstruction) <= 0.02
    assert len(grouped.data) < 0.9 * len(p_only.data), (len(grouped.data), len(p_only.data))


def test_gop_out_of_range_is_refused(sample):
    faces, frames = sample
    with pytest.raises(sac.InvalidArgumentError, match="gop"):
        sac.encode(faces, frames[:4], gop=65, backend="cpu")
    with pytest.raises(ValueError, match="gop"):
        sac.encode(faces, frames[:4], gop=-1, backend="cpu")


@pytest.mark.parametrize("value", [0, 65, 255])
def test_a_stream_declaring_a_bad_gop_is_refused(sample, value):
    faces, frames = sample
    data = bytearray(sac.encode(faces, frames[:6], backend="cpu"))
    at, typ, length = stream_sections(data)[0]
    assert typ == 5 and length == 40, "GRID is the first section, 40 bytes in formats 1.8 and 1.9"
    assert data[at + 8 + 32] == 8
    data[at + 8 + 32] = value
    stream_recrc(data, at, length)
    with pytest.raises(sac.CorruptStreamError, match="frames per group"):
        sac.decode(bytes(data), backend="cpu")


def test_every_prefix_of_a_grouped_stream_fails_cleanly_or_decodes_exactly(sample):
    faces, frames = sample
    res = sac.encode_with_details(faces, frames[:10], gop=4, step=0.05, backend="cpu")
    # every cut through the frame sections, in steps that land in every section
    check_every_prefix(res.data, res.reconstruction)


def test_random_access_frames_from_frame_0_are_chosen_when_smaller(sample):
    # the sample's later frames resemble frame 0 far more than nothing does: the encoder codes
    # its random-access frames from frame 0 (section type 7), and seeking to any frame after one
    # decodes the same frames as playing the stream through
    faces, frames = sample
    res = sac.encode_with_details(faces, frames[:25], iframe_period=8, step=0.03, backend="cpu")
    types = [typ for _, typ, _ in stream_sections(res.data)]
    assert types.count(7) + types.count(4) == 3 and 7 in types, types
    d = sac.Decoder(res.data, backend="cpu")
    for f in (24, 9, 16, 17, 8):
        d.seek(f)
        assert np.array_equal(d.next_frame(), res.reconstruction[f]), f
    d.close()


def test_the_encoder_chooses_the_group_size_by_the_step(sample):
    """gop 0 (the default): 8 at fine steps, 16 from 0.2 mean edge lengths (sac.h), where the
    longer group is cheaper at the same STED; an explicit gop is kept."""
    faces, frames = sample
    x = frames[::3]
    fine = sac.encode_with_details(faces, x, step=0.19, backend="cpu")
    coarse = sac.encode_with_details(faces, x, step=0.2, backend="cpu")
    kept = sac.encode(faces, x, step=0.2, gop=8, backend="cpu")
    assert sac.info(fine.data)["gop"] == 8 and sac.info(coarse.data)["gop"] == 16
    assert sac.info(kept)["gop"] == 8
    _, dec = sac.decode(coarse.data, backend="cpu")
    assert np.array_equal(dec, coarse.reconstruction)
    # under rate control the group follows the step each pass tries
    loose = sac.encode_with_details(faces, x, target_sted=0.1, backend="cpu")
    assert sac.info(loose.data)["gop"] == (16 if loose.stats["step"] >= 0.2 else 8)
