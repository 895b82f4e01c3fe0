"""Format 1.5's connectivity 3 (libsac/src/coding/face_order.c): with the default options the
stream keeps the input's vertex order, face order and corner rotation exactly, coded either as
the triangle list (connectivity 0) or as the traversal coder's faces, the vertex numbering and
the face order, whichever is smaller."""
import numpy as np
import pytest

import sac
from conftest import grid_sheet, stream_sections
from test_reorder import scrambled_sheet


def mesh_bytes(data):
    return [length for _, typ, length in stream_sections(data) if typ == 1][0]


def sheet(g=16, t=4):
    faces, u, v = grid_sheet(g)
    frames = np.array([np.stack([u, v, 0.2 * np.sin(2 * u + 0.3 * f)], axis=1) for f in range(t)], dtype=np.float32)
    return faces, frames


def rotated(faces, seed=4):
    """Each face started at a random corner (orientation kept)."""
    rot = np.random.default_rng(seed).integers(0, 3, len(faces))
    idx = (rot[:, None] + np.arange(3)[None, :]) % 3
    return np.ascontiguousarray(np.take_along_axis(faces, idx, axis=1)).astype(np.int32)


def test_a_list_numbered_by_first_use_stays_a_triangle_list():
    faces, frames = sheet()  # vertices numbered row by row, faces in rows: the list coder's case
    data = sac.encode(faces, frames, step=0.02, backend="cpu")
    assert sac.info(data)["connectivity"] == 0
    dec_faces, _ = sac.decode(data, backend="cpu")
    assert np.array_equal(dec_faces, faces)


@pytest.mark.parametrize("shuffle_faces", [True, False])
def test_a_scrambled_list_is_kept_exactly_as_connectivity_3(shuffle_faces):
    faces, frames = scrambled_sheet(g=16, t=4)
    if not shuffle_faces:  # the numbering scrambled, the faces in their rows, each face rotated
        g_faces, u, v = grid_sheet(16)
        frames = np.array([np.stack([u, v, 0.2 * np.sin(2 * u + 0.3 * f)], axis=1) for f in range(4)], dtype=np.float32)
        perm = np.random.default_rng(3).permutation(len(u))  # new name of old vertex i
        faces = rotated(perm[g_faces])
        scrambled = np.empty_like(frames)
        scrambled[:, perm] = frames
        frames = scrambled
    f0, x0 = faces.copy(), frames.copy()
    res = sac.encode_with_details(faces, frames, step=0.02, backend="cpu")
    assert np.array_equal(faces, f0) and np.array_equal(frames, x0), "the caller's arrays are left alone"
    info = sac.info(res.data)
    assert info["connectivity"] == 3 and (info["version_major"], info["version_minor"]) == (2, 1)
    assert not info["order_free"] and not info["face_order_free"]
    assert "vertex_map" not in res.stats
    dec_faces, dec = sac.decode(res.data, backend="cpu")
    assert np.array_equal(dec_faces, faces), "the same faces, order and first corners"
    assert np.array_equal(dec, res.reconstruction), "positions in the input's vertex order"
    unit = np.linalg.norm(frames[0][faces[:, 0]] - frames[0][faces[:, 1]], axis=1).mean()
    assert np.abs(dec - frames).max() <= 7.0 * 0.02 * unit * 1.0001
    # the frame-by-frame decoder gives the same faces
    d = sac.Decoder(res.data, backend="cpu")
    assert np.array_equal(d.faces, faces)


def test_awkward_connectivity_is_kept_exactly():
    """Non-manifold edges, a duplicate face, a flipped copy, a bowtie, a lone triangle and a
    vertex in no face: every face comes back in its place with its first corner."""
    faces, frames = scrambled_sheet(g=8, t=3)
    n = frames.shape[1]
    a, b, c = (int(x) for x in faces[0])
    extra = [(a, b, n), (b, a, n + 1), (a, b, c), (c, b, a), (n + 2, n + 3, a), (n + 4, n + 5, a), (n + 6, n + 7, n + 8)]
    faces = np.concatenate([faces[:20], np.array(extra, dtype=np.int32), faces[20:]])
    more = np.random.default_rng(5).normal(size=(frames.shape[0], 10, 3)).astype(np.float32)
    frames = np.ascontiguousarray(np.concatenate([frames, more], axis=1))
    res = sac.encode_with_details(faces, frames, step=0.02, backend="cpu")
    assert sac.info(res.data)["connectivity"] == 3
    dec_faces, dec = sac.decode(res.data, backend="cpu")
    assert np.array_equal(dec_faces, faces)
    assert np.array_equal(dec, res.reconstruction)


def test_every_prefix_of_a_connectivity_3_mesh_section_fails_cleanly():
    faces, frames = scrambled_sheet(g=8, t=2)
    data = sac.encode(faces, frames, step=0.05, backend="cpu")
    assert sac.info(data)["connectivity"] == 3
    at, _, length = stream_sections(data)[1]  # MESH
    for cut in range(at, at + 12 + length):
        with pytest.raises(sac.SacError):
            sac.decode(data[:cut], backend="cpu")


def test_on_pjump_the_face_order_costs_what_the_bench_says(shared_animation):
    """pjump's faces follow its surface but not its vertex numbering: the input's face order
    on top of reorder="faces" costs 11.2 bits per vertex (measured), the triangle list 21.8
    more than reorder="faces"; the bounds leave room for a changed traversal."""
    faces, frames = shared_animation("pjump", frames=1)
    kept = sac.encode(faces, frames, step=0.05, backend="cpu")
    faces_only = sac.encode(faces, frames, step=0.05, reorder="faces", backend="cpu")
    assert sac.info(kept)["connectivity"] == 3
    n = frames.shape[1]
    extra = 8.0 * (mesh_bytes(kept) - mesh_bytes(faces_only)) / n
    assert 5.0 < extra < 13.0, extra
    assert np.array_equal(sac.decode(kept, backend="cpu")[0], faces)
