"""Order-free streams (sac_encode_options.reorder, libsac/src/mesh/reorder.c): the encoder
renumbers the vertices and reorders the faces into a traversal order; the decoder gives that
order and the encoder the map."""
import numpy as np
import pytest

import sac
from conftest import grid_sheet, stream_sections


def scrambled_sheet(g=16, t=6, seed=3):
    """A bending sheet whose vertices are numbered at random and whose faces are shuffled:
    the order an exporter may leave, and the one the order-keeping coder pays most for."""
    rng = np.random.default_rng(seed)
    faces, u, v = grid_sheet(g)
    frames = np.array([np.stack([u, v, 0.2 * np.sin(2 * u + 0.3 * f)], axis=1) for f in range(t)], dtype=np.float32)
    perm = rng.permutation(g * g)  # new name of old vertex i
    scrambled = np.empty_like(frames)
    scrambled[:, perm] = frames
    return perm[faces][rng.permutation(len(faces))].astype(np.int32), scrambled


def canonical(faces):
    """Faces as a sorted array, each rotated to start at its smallest index (orientation kept)."""
    f = np.asarray(faces, dtype=np.int64)
    rot = np.array([np.roll(x, -int(np.argmin(x))) for x in f])
    return rot[np.lexsort(rot.T[::-1])]


def mesh_bytes(data):
    return [length for _, typ, length in stream_sections(data) if typ == 1][0]


@pytest.mark.parametrize("mode", ["predictive", "paper"])
def test_a_reordered_stream_decodes_to_the_same_mesh_renumbered(mode):
    faces, frames = scrambled_sheet()
    f0, x0 = faces.copy(), frames.copy()
    opts = dict(mode=mode, bases=12, bits=12) if mode == "paper" else dict(step=0.01)
    kept = sac.encode_with_details(faces, frames, backend="cpu", **opts)
    res = sac.encode_with_details(faces, frames, reorder=True, backend="cpu", **opts)
    assert np.array_equal(faces, f0) and np.array_equal(frames, x0), "the caller's arrays are left alone"
    assert "vertex_map" not in kept.stats
    vm = res.stats["vertex_map"]
    assert np.array_equal(np.sort(vm), np.arange(frames.shape[1])), "a permutation"
    dec_faces, dec = sac.decode(res.data, backend="cpu")
    assert np.array_equal(dec, res.reconstruction)
    # the same triangles, each with its orientation, in the new numbering
    assert np.array_equal(canonical(dec_faces), canonical(vm[faces]))
    # the same geometry: the order-kept stream and the reordered one agree on every input vertex
    _, dec_kept = sac.decode(kept.data, backend="cpu")
    if mode == "predictive":
        unit = np.linalg.norm(frames[0][faces[:, 0]] - frames[0][faces[:, 1]], axis=1).mean()
        assert np.abs(dec[:, vm] - frames).max() <= 5.6 * 0.01 * unit * 1.0001
    else:  # the basis and the anchors follow the numbering: the error is alike, not the same
        err, err_kept = np.abs(dec[:, vm] - frames).max(), np.abs(dec_kept - frames).max()
        assert err < 2 * err_kept + 1e-4, (err, err_kept)
    # the point of it: the connectivity costs far less (measured: about 0.26 of the kept order's)
    assert mesh_bytes(res.data) < 0.7 * mesh_bytes(kept.data), (mesh_bytes(res.data), mesh_bytes(kept.data))


def test_reorder_keeps_an_isolated_vertex_and_every_component():
    faces, frames = scrambled_sheet(g=6, t=3)
    n = frames.shape[1]
    # a second component and a vertex in no face
    faces = np.concatenate([faces, faces[:4] + n]).astype(np.int32)
    frames = np.concatenate([frames, frames + 2.0, frames[:, :1] - 1.0], axis=1)
    res = sac.encode_with_details(faces, frames, step=0.02, reorder=True, backend="cpu")
    vm = res.stats["vertex_map"]
    dec_faces, dec = sac.decode(res.data, backend="cpu")
    assert np.array_equal(canonical(dec_faces), canonical(vm[faces]))
    assert vm[-1] == frames.shape[1] - 1, "a vertex in no face is numbered last"
    assert np.array_equal(dec, res.reconstruction)
