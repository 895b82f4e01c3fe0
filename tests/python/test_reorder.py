"""Order-free streams (sac_encode_options.reorder, libsac/src/mesh/reorder.c): the encoder
renumbers the vertices and reorders the faces into a traversal order; the decoder gives that
order and the encoder the map."""
import pathlib

import numpy as np
import pytest

import sac
from conftest import grid_sheet, stream_recrc, stream_sections

ROOT = pathlib.Path(__file__).resolve().parents[2]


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
        assert np.abs(dec[:, vm] - frames).max() <= 7.0 * 0.01 * unit * 1.0001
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


# ---------------------------------------------------------------- the traversal coder (format 1.3)

def grid_byte(data, offset):
    """A byte of the GRID section's payload (doc/format.md: 34 is intra_shift, 35 connectivity, 36 coder)."""
    at, typ, length = stream_sections(data)[0]
    assert typ == 5 and length == 40  # formats 1.8 and 1.9
    return data[at + 8 + offset]


def test_a_reordered_predictive_stream_codes_its_faces_as_a_traversal():
    faces, frames = scrambled_sheet(g=40, t=2)
    kept = sac.encode(faces, frames, step=50.0, backend="cpu")
    res = sac.encode_with_details(faces, frames, step=50.0, reorder=True, backend="cpu")
    paper = sac.encode(faces, frames, mode="paper", bases=8, bits=8, frame0_bits=1, reorder=True, backend="cpu")
    # the scrambled numbering defeats the triangle list: reorder 0 keeps the orders as
    # connectivity 3 (traversal, numbering, face order; format 1.5)
    assert grid_byte(kept, 35) == 3 and grid_byte(res.data, 35) == 1
    assert not sac.info(kept)["order_free"] and sac.info(res.data)["order_free"]
    assert sac.info(res.data)["intra_shift"] == 2  # a coarse step: frame 0 four times finer
    dec_faces, _ = sac.decode(res.data, backend="cpu")
    assert np.array_equal(canonical(dec_faces), canonical(res.stats["vertex_map"][faces]))
    # at a step of 50 edge lengths the positions cost next to nothing: MESH is the connectivity.
    # The triangle-list coder pays a cache slot and a rotation per triangle even in traversal
    # order (the paper mode's reorder); the traversal coder's gates are implicit (measured:
    # 1.7 against 6.4 bits per vertex here)
    n = frames.shape[1]
    bpv = 8 * mesh_bytes(res.data) / n
    assert bpv < 3.0, bpv
    assert mesh_bytes(res.data) < 0.5 * mesh_bytes(paper), (mesh_bytes(res.data), mesh_bytes(paper))


def test_the_traversal_coder_keeps_awkward_connectivity():
    """Non-manifold edges, a flipped face, a bowtie vertex and a lone triangle round-trip as a set."""
    faces, frames = scrambled_sheet(g=8, t=3)
    n = frames.shape[1]
    a, b, c = (int(x) for x in faces[0])
    extra = [(a, b, n), (b, a, n + 1),           # a third and a fourth face on edge (a, b)
             (c, b, a),                          # faces[0] again, flipped
             (n + 2, n + 3, a), (n + 4, n + 5, a),  # two fans meeting only at a (a bowtie)
             (n + 6, n + 7, n + 8)]              # a component of one triangle
    faces = np.concatenate([faces, np.array(extra, dtype=np.int32)])
    rng = np.random.default_rng(5)
    more = rng.normal(size=(frames.shape[0], 9, 3)).astype(np.float32)
    frames = np.concatenate([frames, more], axis=1)
    res = sac.encode_with_details(faces, frames, step=0.02, reorder=True, backend="cpu")
    dec_faces, dec = sac.decode(res.data, backend="cpu")
    assert np.array_equal(canonical(dec_faces), canonical(res.stats["vertex_map"][faces]))
    assert np.array_equal(dec, res.reconstruction)


def test_every_prefix_and_a_wrong_coder_byte_fail_cleanly():
    faces, frames = scrambled_sheet(g=10, t=3)
    data = sac.encode(faces, frames, step=0.05, reorder=True, backend="cpu")
    at, _, length = stream_sections(data)[1]  # MESH
    for cut in range(at, at + 12 + length):
        with pytest.raises(sac.SacError):
            sac.decode(data[:cut], backend="cpu")
    # the traversal's bits read as a triangle list: an error, or faces that are valid
    from conftest import stream_recrc
    bad = bytearray(data)
    g_at, _, g_len = stream_sections(data)[0]
    bad[g_at + 8 + 35] = 0
    stream_recrc(bad, g_at, g_len)
    try:
        f, x = sac.decode(bytes(bad), backend="cpu")
    except sac.SacError:
        return
    assert f.min() >= 0 and f.max() < frames.shape[1] and np.isfinite(x).all()


# ---------------------------------------------------------------- the vertex order kept (format 1.4)

def test_reorder_faces_keeps_the_vertex_order_and_the_faces_as_oriented_sets():
    faces, frames = scrambled_sheet(g=24, t=4)
    f0, x0 = faces.copy(), frames.copy()
    kept = sac.encode_with_details(faces, frames, step=0.01, backend="cpu")
    res = sac.encode_with_details(faces, frames, step=0.01, reorder="faces", backend="cpu")
    assert np.array_equal(faces, f0) and np.array_equal(frames, x0), "the caller's arrays are left alone"
    assert "vertex_map" not in res.stats, "the vertex order is the input's"
    info = sac.info(res.data)
    assert info["order_free"] is False and info["face_order_free"] is True
    assert grid_byte(res.data, 35) == 2
    dec_faces, dec = sac.decode(res.data, backend="cpu")
    assert np.array_equal(dec, res.reconstruction)
    # the input's vertex order: the same error as the order-kept stream, vertex by vertex
    step = sac.info(res.data)["grid_step"]
    assert np.abs(dec - frames).max() <= 7.0 * step
    assert np.abs(dec - kept.reconstruction).max() <= 2 * 7.0 * step
    assert np.array_equal(canonical(dec_faces), canonical(faces))
    assert not np.array_equal(dec_faces, faces), "the faces come in the coder's order"
    # even a random numbering (about log2(n) bits per vertex) costs less than the triangle
    # list in a random order
    assert mesh_bytes(res.data) < mesh_bytes(kept.data)
    d = sac.Decoder(res.data, backend="cpu")
    for f in (3, 0, 2):
        d.seek(f)
        assert np.array_equal(d.next_frame(), res.reconstruction[f])
    d.close()


def test_reorder_faces_on_the_sample_costs_between_the_two_orders():
    faces, frames = sac.load(ROOT / "python" / "sac" / "data" / "cloth_vellum_drape.npz")
    sizes = [len(sac.encode(faces, frames[:10], step=0.05, reorder=r, backend="cpu")) for r in (False, "faces", True)]
    assert sizes[2] < sizes[1] < sizes[0], sizes


def test_reorder_faces_is_the_predictive_modes_and_other_values_are_refused():
    faces, frames = scrambled_sheet(g=8, t=2)
    with pytest.raises(sac.InvalidArgumentError, match="reorder 2"):
        sac.encode(faces, frames, mode="paper", bases=8, reorder="faces", backend="cpu")
    with pytest.raises(ValueError, match="reorder"):
        sac.encode(faces, frames, reorder="vertices", backend="cpu")


def test_a_damaged_vertex_numbering_is_refused_cleanly():
    # every byte of the MESH block's tail (where the numbering lies) changed, crcs made right:
    # the decoder either refuses the stream with a stream error or decodes some mesh, and the
    # numbering it gives is a permutation
    faces, frames = scrambled_sheet(g=8, t=2)
    data = sac.encode(faces, frames, step=0.05, reorder="faces", backend="cpu")
    at, typ, length = [s for s in stream_sections(data) if s[1] == 1][0]
    refused = 0
    for off in range(max(0, length - 48), length):
        b = bytearray(data)
        b[at + 8 + off] ^= 0x5A
        stream_recrc(b, at, length)
        try:
            dec_faces, _ = sac.decode(bytes(b), backend="cpu")
        except (sac.CorruptStreamError, sac.TruncatedStreamError):
            refused += 1
            continue
        assert dec_faces.min() >= 0 and dec_faces.max() < frames.shape[1]
    assert refused > 0
