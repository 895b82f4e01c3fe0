"""The Python layer's checks of sac.encode's arguments (README.md, "Input checks"): dtypes,
shapes and counts are checked before anything reaches C, and every error names the
offending argument (and the frame, vertex or face where there is one)."""
import numpy as np
import pytest

import sac
from conftest import make_animation


@pytest.fixture(scope="module")
def anim():
    return make_animation(nx=5, ny=4, t=3)


def _raises(exc, match, faces, frames, **kw):
    with pytest.raises(exc, match=match):
        sac.encode(faces, frames, backend="cpu", **kw)


def test_dtypes_name_the_argument(anim):
    faces, frames = anim
    _raises(TypeError, "faces", faces.astype(np.float64), frames)
    _raises(TypeError, "frames", faces, frames.astype(bool))
    _raises(TypeError, "frames", faces, frames.astype(np.complex64))
    _raises(TypeError, "frames", faces, np.array([["a", "b", "c"]] * 20)[None])


def test_shapes_name_the_argument(anim):
    faces, frames = anim
    _raises(ValueError, "faces", faces[:, :2], frames)
    _raises(ValueError, "faces", faces.ravel(), frames)
    _raises(ValueError, "frames", faces, frames[:, :, :2])
    _raises(ValueError, "frames", faces, frames[None])


def test_vertex_counts_that_differ_between_frames_name_the_frame(anim):
    faces, frames = anim
    ragged = [frames[0], frames[1], frames[2][:-1]]
    _raises(ValueError, r"frames: frame 2 has shape \(19, 3\) but frame 0 has \(20, 3\)", faces, ragged)
    assert sac.decode(sac.encode(faces, list(frames), backend="cpu"), backend="cpu")[1].shape == frames.shape


def test_indices_out_of_range_or_repeated(anim):
    faces, frames = anim
    bad = faces.copy()
    bad[3, 1] = 20
    _raises(ValueError, "faces", bad, frames)
    bad[3, 1] = -1
    _raises(ValueError, "faces", bad, frames)
    bad[3, 1] = bad[3, 0]
    _raises(sac.errors.BadMeshError, "face 3 repeats a vertex", bad, frames)


def test_non_finite_and_out_of_float32_range_name_frame_and_vertex(anim):
    faces, frames = anim
    x = frames.astype(np.float64)
    x[2, 7, 1] = np.nan
    _raises(sac.errors.BadMeshError, "frame 2, vertex 7", faces, x)
    x[2, 7, 1] = np.inf
    _raises(sac.errors.BadMeshError, "frame 2, vertex 7", faces, x)
    x[2, 7, 1] = 1e300
    _raises(ValueError, "frame 2, vertex 7: a coordinate is beyond the float32 range", faces, x)


def test_options_name_the_option(anim):
    faces, frames = anim
    _raises(ValueError, "bases", faces, frames, mode="paper", bases=-1)
    _raises(ValueError, "bases", faces, frames, mode="paper", bases=10**6)
    _raises(ValueError, "bits", faces, frames, mode="paper", bases=5, bits=25)
    _raises(ValueError, "mode", faces, frames, mode="zip")


@pytest.mark.parametrize("mode", ["paper", "predictive"])
def test_unusual_meshes_are_handled(anim, mode):
    """Non-manifold edges, a repeated triangle, an isolated vertex: they encode, and the
    decoder gives the encoder's reconstruction bit for bit."""
    faces, frames = anim
    flap = np.concatenate([frames, frames[:, :1] + np.float32([0.0, 0.0, 0.3])], axis=1)  # vertex 20
    faces2 = np.concatenate([faces, [[faces[0, 0], faces[0, 1], 20]], faces[:1]])
    frames2 = np.concatenate([flap, flap[:, :1] - np.float32(0.5)], axis=1)  # vertex 21: isolated
    res = sac.encode_with_details(faces2, frames2, mode=mode, backend="cpu", **({"bases": 8} if mode == "paper" else {}))
    _, dec = sac.decode(res.data, backend="cpu")
    assert np.array_equal(dec.view(np.uint32), res.reconstruction.view(np.uint32))
    assert np.abs(dec - frames2).max() < (0.2 if mode == "paper" else 0.05)
