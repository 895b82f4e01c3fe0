"""The evaluation harness (bench/rd.py, bench/peers): it measures with the library's own
metrics, and every peer round-trips a small generated animation through its own stream with
finite error that falls as the rate rises. Peers whose packages are missing are skipped,
saying what to install."""
import pathlib
import sys

import numpy as np
import pytest

import sac
from conftest import make_animation

ROOT = pathlib.Path(__file__).resolve().parents[2]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

from bench import peers, plots, rd  # noqa: E402

#: Per peer, a low-rate and a high-rate setting for the round trip.
SETTINGS = {
    "sac": ({"step": 0.5}, {"step": 0.005}),
    "sac_paper": ({"bases": 3, "bits": 8}, {"bases": 40, "bits": 18}),
    "draco": ({"bits": 7}, {"bits": 14}),
    "meshopt": ({"bits": 7}, {"bits": 14}),
    "meshopt_zstd": ({"bits": 7}, {"bits": 14}),
    "pca": ({"k": 1, "bits": 6, "affine": False}, {"k": 8, "bits": 14, "affine": False}),  # k >= t - 1: all of it
    "quant": ({"bits": 7}, {"bits": 14}),
}


def test_every_peer_has_a_round_trip_setting():
    assert set(SETTINGS) == set(peers.BY_NAME)


def test_metrics_are_the_librarys():
    # rd.run_one measures with these names: they must be sac's functions, not copies.
    assert rd.kg_error is sac.kg_error
    assert rd.sted is sac.sted


@pytest.fixture(scope="module")
def anim():
    # A 12 x 10 sheet (120 vertices, 198 triangles), 8 frames of a travelling wave.
    return make_animation(nx=12, ny=10, t=8, seed=3)


@pytest.mark.parametrize("name", sorted(SETTINGS))
def test_peer_round_trip(name, anim):
    m = peers.BY_NAME[name]
    ok, why = m.available()
    if not ok:
        pytest.skip("%s unavailable: %s" % (name, why))
    faces, frames = anim
    lo, hi = (rd.run_one(m, faces, frames, p) for p in SETTINGS[name])
    for r in (lo, hi):
        assert np.isfinite([r["kg"], r["sted"], r["bpvf"]]).all()
        assert r["bytes"] > 0 and r["bpvf"] == pytest.approx(8.0 * r["bytes"] / (120 * 8))
        assert r["enc_s_per_frame"] >= 0 and r["dec_s_per_frame"] >= 0
    # More bits buy less error; at 14 bits (or step 0.005) the sheet is close to exact (sac:
    # KG 0.21 % from libsac 0.6.1, whose B-frames that no frame refers to take a wider dead zone)
    assert hi["bytes"] > lo["bytes"]
    assert hi["kg"] < lo["kg"], (lo, hi)
    assert hi["kg"] < {"sac_paper": 5.0, "sac": 0.25}.get(name, 0.05), hi


@pytest.mark.parametrize("name", ["draco", "meshopt", "pca", "quant"])
def test_peer_vertex_matching_restores_the_input_order(name, anim):
    # Decoded vertices come back in the peer's own order; match() must undo it exactly (the
    # relabelled triangles equal the decoded ones) and put each vertex next to its original.
    m = peers.BY_NAME[name]
    ok, why = m.available()
    if not ok:
        pytest.skip("%s unavailable: %s" % (name, why))
    faces, frames = anim
    data = m.encode(faces, frames, **SETTINGS[name][1])
    dec_faces, dec = m.decode(data)
    perm = m.match(faces, frames, data)
    assert peers._common.same_mesh(faces, perm, dec_faces)
    span = float(np.ptp(frames.reshape(-1, 3), axis=0).max())
    assert np.abs(dec[:, perm] - frames).max() < 1e-3 * span


def test_pca_with_the_affine_step_round_trips():
    # Alexa & Mueller's affine pull-back: exact with every component at high precision, worse
    # at low rates here (the sheet's wave makes frame 0 -> frame f badly conditioned as an
    # affine map, which amplifies the quantization error; a property of the method).
    m = peers.pca
    ok, why = m.available()
    if not ok:
        pytest.skip("pca unavailable: %s" % why)
    faces, frames = make_animation(nx=12, ny=10, t=8, seed=3)
    lo, hi = (rd.run_one(m, faces, frames, dict(k=k, bits=b, affine=True)) for k, b in ((1, 8), (8, 22)))
    assert np.isfinite([lo["kg"], hi["kg"]]).all()
    assert hi["kg"] < 0.2 < lo["kg"], (lo, hi)


def test_int_packing_round_trips():
    if peers._common.zstandard is None:
        pytest.skip("zstandard unavailable: pip install zstandard")
    a = np.array([0, -1, 1, -2, 300, -70000, 2 ** 40], dtype=np.int64)
    for codec in ("zstd", "lzma"):
        np.testing.assert_array_equal(peers._common.unpack_ints(peers._common.pack_ints(a, codec), len(a), codec), a)


def test_pareto_front_and_table():
    assert plots.front([(3, 1.0), (1, 5.0), (2, 6.0), (4, 1.0), (5, 0.5)]) == [(1, 5.0), (3, 1.0), (5, 0.5)]
    rows = [dict(animation="a", method="x", params="p=%d" % i, bpvf=b, kg=k, sted=s)
            for i, (b, k, s) in enumerate([(4.0, 0.4, 0.01), (2.0, 0.45, 0.03), (6.0, 0.1, 0.005)])]
    rows.append(dict(animation="a", method="y", params="p=9", bpvf=1.0, kg=0.9, sted=0.01))
    table = plots.pareto_table(rows, ["x", "y"], ["a"], 0.5, 0.02)
    assert "| x | 4.000 (p=0) |" in table
    assert "| y | not reached (1 runs; best KG 0.9, STED 0.01) |" in table
