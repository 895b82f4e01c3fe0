"""Format 1.9's vertex steps (GRID's plan bit 0x10; libsac/src/predictive/predict.c,
sac__pred_scale): in inter-coded frames vertex v's step is the grid step times
sqrt(h_v / mean h), clamped to [1/2, 2], h_v the harmonic mean of the lengths of the edges at v
in decoded frame 0. STED measures each edge's change relative to its length; a finer step where
the triangles are small spends the bits where it looks. The encoder's default tries them under
a STED target where STED binds."""
import zlib

import numpy as np
import pytest

import sac
from conftest import check_every_prefix, grid_sheet, stream_recrc, stream_sections

GRID = 5
# |error| <= drift_max + the dead zone's length in P-frames (sac.h): 0.6, 0.6, 0.75 steps
P_DEAD_ZONE = float(np.sqrt(0.6 ** 2 + 0.6 ** 2 + 0.75 ** 2))


def graded(g=14, t=10, grade=2.5):
    """A g x g sheet whose columns are spaced as u ** grade (triangles 20 times smaller at one
    edge than at the other) rolling up over t frames."""
    faces, u, v = grid_sheet(g)
    u = u ** grade
    frames = []
    for f in range(t):
        k = 0.35 * f
        x = np.sin(k * u) / k if k else u
        z = (1 - np.cos(k * u)) / k if k else 0 * u
        frames.append(np.stack([x, v + 0.02 * f * u, z + 0.01 * f * v * v], axis=1))
    return faces, np.array(frames, dtype=np.float32)


def reference_scale(faces, pos0):
    """sac__pred_scale from doc/format.md, in numpy: each face gives its two edges at each of
    its corners; h_v = their count / the sum of 1 / length (zero lengths left out)."""
    n = len(pos0)
    e = np.concatenate([faces[:, [0, 1]], faces[:, [1, 2]], faces[:, [2, 0]]]).astype(np.int64)
    length = np.linalg.norm(pos0[e[:, 0]].astype(np.float64) - pos0[e[:, 1]], axis=1)
    ok = length > 0
    ends = np.concatenate([e[ok, 0], e[ok, 1]])
    inv = np.bincount(ends, np.concatenate([1 / length[ok]] * 2), n)
    cnt = np.bincount(ends, None, n)
    h = np.where(cnt > 0, cnt / np.where(inv > 0, inv, 1), 0)
    mean = h[cnt > 0].mean()
    return np.clip(np.where(cnt > 0, np.sqrt(h / mean), 1.0), 0.5, 2.0)


@pytest.fixture(scope="module")
def anim():
    return graded()


def per_vertex_error(frames, res):
    return np.linalg.norm(res.reconstruction.astype(np.float64) - frames, axis=2)  # (t, n)


def test_each_vertex_keeps_the_bound_in_its_own_steps(anim):
    """P-frames only, no drift to follow: |error_v| <= the dead zone in v's own step. With the
    uniform step the small triangles' vertices break that bound: the test tells them apart."""
    faces, frames = anim
    x0 = frames[0].astype(np.float64)
    unit = np.linalg.norm(x0[faces] - x0[np.roll(faces, -1, axis=1)], axis=2).mean()  # the step's unit: mean edge
    step = 0.3
    kw = dict(step=step, gop=1, drift_max=1e-9, temporal_filter=False, backend="cpu")
    on = sac.encode_with_details(faces, frames, vertex_steps=True, **kw)
    off = sac.encode_with_details(faces, frames, vertex_steps=False, **kw)
    assert sac.info(on.data)["vertex_steps"] == 1 and sac.info(off.data)["vertex_steps"] == 0
    scale = reference_scale(faces, on.reconstruction[0])
    assert scale.min() < 0.6 and scale.max() > 1.25  # the steps differ by more than 2 times
    bound = (P_DEAD_ZONE + 1e-6) * step * unit * scale
    err_on, err_off = per_vertex_error(frames, on)[1:], per_vertex_error(frames, off)[1:]
    assert (err_on <= bound * (1 + 1e-9)).all(), np.max(err_on / bound)
    assert (err_off > bound).any()
    # and the error follows the scale: the large triangles' vertices carry more of it
    small, large = scale < 0.75, scale > 1.15
    ratio_on = err_on[:, large].mean() / err_on[:, small].mean()
    ratio_off = err_off[:, large].mean() / err_off[:, small].mean()
    assert ratio_on > 1.5 * ratio_off, (ratio_on, ratio_off)


def test_decoding_seeking_and_every_prefix_give_the_reconstruction(anim):
    faces, frames = anim
    res = sac.encode_with_details(faces, frames, step=0.05, gop=4, iframe_period=8, vertex_steps=True,
                                  backend="cpu")
    _, dec = sac.decode(res.data)
    assert np.array_equal(dec, res.reconstruction)
    d = sac.Decoder(res.data, backend="cpu")
    for f in (7, 2, 9, 0, 5):
        d.seek(f)
        assert np.array_equal(d.next_frame(), res.reconstruction[f]), f
    d.close()
    check_every_prefix(res.data, res.reconstruction, cuts=80)


def test_the_encoder_chooses_them_where_sted_binds(anim):
    faces, frames = anim
    # decode_speed 0: on this clip the default level's uniform step happens to win
    auto = sac.encode_with_details(faces, frames, target_sted=0.02, decode_speed=0, backend="cpu")
    off = sac.encode_with_details(faces, frames, target_sted=0.02, decode_speed=0, vertex_steps=False, backend="cpu")
    st = sac.sted(faces, frames, auto.reconstruction)
    assert 0.9 * 0.02 <= st <= 0.02
    assert sac.info(auto.data)["vertex_steps"] == 1 and sac.info(off.data)["vertex_steps"] == 0
    assert len(auto.data) < len(off.data)
    # a fixed step, a bpvf target and a KG target alone stay uniform
    for kw in (dict(step=0.05), dict(target_bpvf=3.0), dict(target_kg=1.0)):
        assert sac.info(sac.encode(faces, frames[:5], backend="cpu", **kw))["vertex_steps"] == 0, kw


def test_a_format_1_8_stream_may_not_ask_for_them(anim):
    faces, frames = anim
    data = bytearray(sac.encode(faces, frames[:4], step=0.05, vertex_steps=True, backend="cpu"))
    assert (int.from_bytes(data[8:10], "little"), int.from_bytes(data[10:12], "little")) == (2, 1)
    data[8], data[10] = 1, 8
    data[60:64] = zlib.crc32(bytes(data[:60])).to_bytes(4, "little")
    with pytest.raises(sac.CorruptStreamError, match="vertex steps .* format 1.8"):
        sac.decode(bytes(data))
    # the plan's other bits stay reserved
    data = bytearray(sac.encode(faces, frames[:4], step=0.05, backend="cpu"))
    at, typ, length = stream_sections(bytes(data))[0]
    assert typ == GRID
    data[at + 8 + 38] |= 0x20
    stream_recrc(data, at, length)
    with pytest.raises(sac.CorruptStreamError, match="reserved bits"):
        sac.decode(bytes(data))


def test_vertex_steps_takes_none_or_a_bool(anim):
    faces, frames = anim
    with pytest.raises(ValueError, match="vertex_steps"):
        sac.encode(faces, frames[:3], vertex_steps=1)
