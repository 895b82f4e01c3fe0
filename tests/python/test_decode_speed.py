"""decode_speed: each level caps what the decoder computes per vertex (the mixed references and
the post-filter's passes, which the stream's GRID section records), and every level's stream
decodes to the encoder's reconstruction."""
import pathlib

import numpy as np
import pytest

import sac
from conftest import check_every_prefix, stream_sections

INTER = (3, 6)  # PFRAME, BFRAME
IDENTITY = 4  # format 2.1: fit values 4..7 are the fits toward the identity
SAMPLE = pathlib.Path(sac.__file__).parent / "data" / "cloth_vellum_drape.npz"


@pytest.fixture(scope="module")
def clip():
    faces, frames = sac.load(SAMPLE)
    return faces, frames[:20]


def fit_bytes(data):
    return [data[at + 12] for at, typ, _ in stream_sections(data) if typ in INTER]


@pytest.mark.parametrize("level, more, passes, dist", [(0, 8, 2, 1), (1, 4, 1, 1), (2, 2, 1, 1), (3, 0, 0, 1), (4, 0, 0, 0)])
def test_each_level_caps_mixes_and_filter_passes_and_round_trips(clip, level, more, passes, dist):
    faces, frames = clip
    res = sac.encode_with_details(faces, frames, decode_speed=level, backend="cpu")
    info = sac.info(res.data)
    assert (info["mixed_refs"], info["temporal_filter"]) == (more, passes)
    assert info["distance_weight"] == dist  # level 4's ring weights do not fall with distance
    assert (info["version_major"], info["version_minor"]) == (2, 1)
    fits = fit_bytes(res.data)
    assert len(fits) == len(frames) - 1
    if level == 4:  # no rotation: every frame's fit is one toward the identity, none mixes
        assert all(IDENTITY <= f < 2 * IDENTITY for f in fits), fits
    _, dec = sac.decode(res.data, backend="cpu")
    assert np.array_equal(dec, res.reconstruction)


def test_every_prefix_of_a_level_4_stream_fails_cleanly_or_decodes_exactly(clip):
    faces, frames = clip
    res = sac.encode_with_details(faces, frames[:12], decode_speed=4, step=0.03, backend="cpu")
    check_every_prefix(res.data, res.reconstruction, cuts=60)


def test_a_level_caps_but_never_raises_what_the_caller_set(clip):
    faces, frames = clip
    info = sac.info(sac.encode(faces, frames, decode_speed=1, mixed_refs=2, backend="cpu"))
    assert info["mixed_refs"] == 2
    info = sac.info(sac.encode(faces, frames, decode_speed=2, temporal_filter=False, backend="cpu"))
    assert info["temporal_filter"] == 0
    info = sac.info(sac.encode(faces, frames, decode_speed=3, tuning={"distance_weight": 0}, backend="cpu"))
    assert info["distance_weight"] == 0
    # level 1 is the default: the same bytes as no option
    assert sac.encode(faces, frames, decode_speed=1, backend="cpu") == sac.encode(faces, frames, backend="cpu")


def test_bad_levels_and_the_paper_mode_are_refused_by_name(clip):
    faces, frames = clip
    with pytest.raises(ValueError, match="decode_speed"):
        sac.encode(faces, frames, decode_speed=5)
    with pytest.raises(sac.InvalidArgumentError, match="decode_speed"):
        sac.encode(faces, frames[:3], mode="paper", decode_speed=0)
