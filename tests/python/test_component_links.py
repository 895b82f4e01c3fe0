"""Format 1.7's component links (libsac/src/predictive/predict.c, sac__pred_link): the first
vertices of each connected component after the first, whose own decoded surface is too small
for a local fit, are predicted from the surface of the earlier components nearest the
component's first vertex in frame 0; GRID's last byte says whether a stream does it."""
import numpy as np
import pytest

import sac
from conftest import check_every_prefix, grid_sheet


def feathered_sheet(g=16, pieces=12, t=33, seed=5):
    """A sheet that bends and drifts, with `pieces` small separate patches (3 x 3 vertices,
    their own components) just above it, each carried by the sheet's motion at the point it
    sits on: the chicken's feathers, in miniature."""
    faces, u, v = grid_sheet(g)
    pf, pu, pv = grid_sheet(3)
    rng = np.random.default_rng(seed)
    anchors = rng.integers(0, g * g, pieces)
    all_faces = [faces] + [pf + g * g + 9 * i for i in range(pieces)]

    def surface(f, uu, vv):
        k = 2.0 * np.sin(2 * np.pi * f / 23) + 0.01
        return np.stack([np.sin(k * uu) / k + 0.015 * f, vv + 0.05 * np.sin(2 * np.pi * f / 9) * uu,
                         (1 - np.cos(k * uu)) / k], axis=-1)

    frames = []
    for f in range(t):
        parts = [surface(f, u, v)]
        for a in anchors:  # a patch 0.08 wide, lifted 0.03 off the sheet where it sits
            du, dv = u[a] + 0.08 * pu, v[a] + 0.08 * pv
            p = surface(f, du, dv)
            p[:, 2] += 0.03
            parts.append(p)
        frames.append(np.concatenate(parts))
    return np.concatenate(all_faces).astype(np.int32), np.array(frames, dtype=np.float32)


@pytest.fixture(scope="module")
def feathered():
    return feathered_sheet()


def test_small_components_cost_far_less_when_linked_to_the_surface_next_to_them(feathered):
    faces, frames = feathered
    linked = sac.encode_with_details(faces, frames, target_sted=0.012, backend="cpu")
    plain = sac.encode_with_details(faces, frames, target_sted=0.012, component_links=False, backend="cpu")
    assert sac.info(linked.data)["component_links"] == 1 and sac.info(plain.data)["component_links"] == 0
    assert sac.info(linked.data)["ncomponents"] == 13
    # measured at the same STED (0.0110 against 0.0117): 2442 bytes against 4007
    assert len(linked.data) < 0.75 * len(plain.data), (len(linked.data), len(plain.data))
    for res in (linked, plain):
        assert sac.sted(faces, frames, res.reconstruction) <= 0.012
        _, dec = sac.decode(res.data, backend="cpu")
        assert np.array_equal(dec, res.reconstruction)


def test_one_component_codes_the_same_frames_either_way():
    faces, u, v = grid_sheet(12)
    frames = np.array([np.stack([u, v + 0.01 * f * u, 0.1 * np.sin(3 * u + 0.2 * f)], axis=1) for f in range(12)],
                      dtype=np.float32)
    linked = sac.encode_with_details(faces, frames, step=0.02, backend="cpu")
    plain = sac.encode_with_details(faces, frames, step=0.02, component_links=False, backend="cpu")
    assert sac.info(linked.data)["component_links"] == 1 and sac.info(plain.data)["component_links"] == 0
    assert len(linked.data) == len(plain.data)
    assert np.array_equal(linked.reconstruction, plain.reconstruction)


def test_a_soup_of_more_components_than_are_linked_round_trips():
    """300 separate triangles: every vertex is in a component's first three, the first 257
    components are linked, the rest are not; the decoder must agree with the encoder."""
    rng = np.random.default_rng(2)
    k = 300
    base = rng.uniform(0, 1, (k, 1, 3)) + np.array([[0, 0, 0], [0.02, 0, 0], [0, 0.02, 0]])[None]
    faces = np.arange(3 * k, dtype=np.int32).reshape(k, 3)
    frames = np.array([(base + 0.01 * f * np.array([1.0, 0.5, 0.0])).reshape(-1, 3) for f in range(9)],
                      dtype=np.float32)
    res = sac.encode_with_details(faces, frames, step=0.05, reorder=True, backend="cpu")
    assert sac.info(res.data)["ncomponents"] == k and sac.info(res.data)["component_links"] == 1
    _, dec = sac.decode(res.data, backend="cpu")
    assert np.array_equal(dec, res.reconstruction)
    check_every_prefix(res.data, res.reconstruction, cuts=40)


def test_component_links_must_be_a_bool(feathered):
    faces, frames = feathered
    with pytest.raises(ValueError, match="component_links"):
        sac.encode(faces, frames[:3], component_links=1)


def test_the_linked_stream_decodes_on_every_prefix(feathered):
    faces, frames = feathered
    res = sac.encode_with_details(faces, frames[:12], step=0.05, backend="cpu")
    check_every_prefix(res.data, res.reconstruction, cuts=60)


def test_the_stream_names_its_vertex_order_and_the_decoder_follows_it(feathered):
    """Format 1.7's plan byte (GRID's last): bit 1, the vertex order "most decoded first", and
    bit 2, the decoded neighbours' weight, which libsac 0.8.0 always writes; a 1.6 stream
    (38-byte GRID) is breadth-first. Coded in
    one order and decoded in the other, the frames come out different (or the stream is
    refused): the order is part of the format, and a wrong one is never silently the same."""
    import pathlib
    from conftest import stream_recrc, stream_sections
    faces, frames = feathered
    res = sac.encode_with_details(faces, frames[:9], step=0.03, backend="cpu")
    assert sac.info(res.data)["coding_order"] == 1
    golden = pathlib.Path(__file__).resolve().parents[1] / "golden" / "predictive-v1.6-mixed.sac"
    old = golden.read_bytes()
    assert sac.info(old)["coding_order"] == 0 and sac.info(old)["component_links"] == 0
    at, typ, length = stream_sections(res.data)[0]
    assert typ == 5 and length == 40 and res.data[at + 8 + 38] == 0x0F
    flipped = bytearray(res.data)
    flipped[at + 8 + 38] ^= 0x02
    stream_recrc(flipped, at, length)
    assert sac.info(bytes(flipped))["coding_order"] == 0
    try:
        _, dec = sac.decode(bytes(flipped), backend="cpu")
    except sac.SacError:
        return
    assert not np.array_equal(dec[1:], res.reconstruction[1:])
    assert np.array_equal(dec[0], res.reconstruction[0])  # frame 0 does not depend on it
