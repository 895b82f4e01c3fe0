"""The paper-mode codec end to end: round trips, the closed loop (decoder == encoder's
reconstruction, bit for bit, also in another process), determinism, the Vase claim, symmetric
meshes, the basis check, random access, the ablations, damage, and the command line."""
import hashlib
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import sac
from conftest import shared_data_path, stream_recrc as _recrc, stream_sections as _sections

ROOT = pathlib.Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "python" / "sac" / "data" / "cloth_vellum_drape.npz"


def icosphere(level=2):
    t = (1 + 5 ** 0.5) / 2
    v = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t), (0, -1, -t), (0, 1, -t),
         (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    f = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6),
         (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10),
         (8, 6, 7), (9, 8, 1)]
    verts = [np.array(p, float) / np.linalg.norm(p) for p in v]
    for _ in range(level):
        cache, nf = {}, []
        def mid(a, b):
            key = (min(a, b), max(a, b))
            if key not in cache:
                m = verts[a] + verts[b]
                verts.append(m / np.linalg.norm(m))
                cache[key] = len(verts) - 1
            return cache[key]
        for a, b, c in f:
            ab, bc, ca = mid(a, b), mid(b, c), mid(c, a)
            nf += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        f = nf
    return np.array(f, dtype=np.int32), np.array(verts)


def grid(g=20):
    y, x = np.mgrid[0:g, 0:g] / (g - 1)
    pos = np.stack([x.ravel(), y.ravel(), np.zeros(g * g)], 1)
    idx = np.arange(g * g).reshape(g, g)
    a, b, c, d = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel(), idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    return np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)]).astype(np.int32), pos


def rotation(axis, angle):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K


def bumpy_blob():
    faces, v = icosphere(3)
    r = 1 + 0.25 * np.sin(3 * v[:, 0]) * np.cos(2 * v[:, 1]) + 0.1 * v[:, 2] ** 2
    return faces, v * r[:, None]


def rigid_animation(faces, v, t=8):
    frames = []
    for i in range(t):
        R = rotation([0.3, 1, 0.2], 0.15 * i)
        frames.append(v @ R.T + np.array([0.05 * i, 0.02 * i * i, -0.03 * i]))
    return np.array(frames, dtype=np.float32)


def bending_sheet(g=20, t=10):
    faces, pos = grid(g)
    frames = []
    for i in range(t):
        k = 0.25 * i
        x = pos[:, 0]
        frames.append(np.stack([np.sin(k * x) / k if k else x, pos[:, 1], (1 - np.cos(k * x)) / k if k else 0 * x], 1))
    return faces, np.array(frames, dtype=np.float32)


@pytest.fixture(scope="module")
def sample():
    return sac.load(SAMPLE)


@pytest.fixture(scope="module")
def sample_encoded(sample):
    faces, frames = sample
    return sac.encode_with_details(faces, frames[:20], mode="paper", backend="cpu")


def test_sample_round_trip_matches_the_encoders_reconstruction_bit_for_bit(sample, sample_encoded):
    faces, frames = sample
    data, recon, stats = sample_encoded
    faces2, dec = sac.decode(data, backend="cpu")
    assert np.array_equal(faces2, faces)
    assert dec.shape == (20,) + frames.shape[1:]
    assert np.array_equal(dec, recon)
    kg = sac.kg_error(frames[:20], dec)
    assert kg < 10.0, kg  # the paper's mode on cloth: measured, not tuned (see bench/)
    assert stats["bases"] == 100 and stats["bytes_pframes"] > 0


def test_encoding_twice_gives_identical_bytes(sample, sample_encoded):
    faces, frames = sample
    assert sac.encode(faces, frames[:20], mode="paper", backend="cpu") == sample_encoded.data


def test_a_separate_decoder_process_reproduces_the_reconstruction(tmp_path, sample_encoded):
    data, recon, _ = sample_encoded
    stream = tmp_path / "s.sac"
    stream.write_bytes(data)
    code = ("import sys, hashlib, sac; faces, f = sac.decode(open(sys.argv[1], 'rb').read(), backend='cpu');"
            "print(hashlib.sha256(f.tobytes()).hexdigest())")
    out = subprocess.run([sys.executable, "-c", code, str(stream)], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == hashlib.sha256(recon.tobytes()).hexdigest()


def test_info_reports_counts_options_and_sizes(sample_encoded):
    data = sample_encoded.data
    info = sac.info(data)
    assert (info["nverts"], info["ntris"], info["nframes"]) == (3101, 5912, 20)
    assert info["bits"] == 18 and info["bases"] == 100 and info["mode"] == "paper" and info["polar"]
    assert info["bytes_total"] == len(data)
    parts = info["bytes_header"] + info["bytes_mesh"] + info["bytes_basis"] + info["bytes_pframes"]
    assert parts + 16 == len(data)  # + the END section
    assert info["bpvf"] == pytest.approx(8 * len(data) / (3101 * 20))


def test_vase_claim_rigid_motion_decodes_exactly_for_every_l_from_1_to_100():
    faces, v = bumpy_blob()
    frames = rigid_animation(faces, v, t=6)
    worst = 0.0
    for l in range(1, 101):
        data = sac.encode(faces, frames, bases=l, mode="paper", backend="cpu")
        _, dec = sac.decode(data, backend="cpu")
        worst = max(worst, sac.kg_error(frames, dec))
    assert worst < 0.01, worst


def test_symmetric_meshes_round_trip_where_eigenvalues_repeat():
    faces, v = icosphere(3)  # the sphere: eigenvalue multiplicities 1, 3, 5, 7, ...
    frames = np.array([v * (1 + 0.05 * i * v[:, :1]) for i in range(5)], dtype=np.float32)
    res = sac.encode_with_details(faces, frames, bases=30, mode="paper", backend="cpu")
    assert sac.info(res.data)["bases"] <= 30
    _, dec = sac.decode(res.data, backend="cpu")
    assert np.array_equal(dec, res.reconstruction)
    assert sac.kg_error(frames, dec) < 5
    faces, frames = bending_sheet()  # the square sheet: repeated eigenvalues by symmetry
    res = sac.encode_with_details(faces, frames, bases=40, mode="paper", backend="cpu")
    _, dec = sac.decode(res.data, backend="cpu")
    assert np.array_equal(dec, res.reconstruction)
    assert sac.kg_error(frames, dec) < 5


def test_a_decoder_whose_basis_differs_refuses(sample_encoded):
    data = bytearray(sample_encoded.data)
    off, typ, length = _sections(data)[1]
    assert typ == 2  # BASIS
    # flip the sign of basis 5's probe product (the fingerprint's float at 2*5+1)
    nclusters = int.from_bytes(data[off + 10:off + 12], "little")
    fp = off + 8 + 4 + 2 * nclusters + 4 * (2 * 5 + 1)
    data[fp + 3] ^= 0x80
    _recrc(data, off, length)
    with pytest.raises(sac.BasisMismatchError):
        sac.decode(bytes(data), backend="cpu")


def test_iframes_give_random_access(sample):
    faces, frames = sample
    res = sac.encode_with_details(faces, frames[:13], iframe_period=5, mode="paper", backend="cpu")
    dec = sac.Decoder(res.data, backend="cpu")
    dec.seek(11)
    assert np.array_equal(dec.next_frame(), res.reconstruction[11])
    dec.seek(3)
    assert np.array_equal(dec.next_frame(), res.reconstruction[3])
    assert dec.position == 4
    _, all_frames = sac.decode(res.data, backend="cpu")
    assert np.array_equal(all_frames, res.reconstruction)
    assert sac.info(res.data)["bytes_iframes"] > 0


def test_ablations_polar_off_and_fixed_width_coding(sample, sample_encoded):
    faces, frames = sample
    for opts in ({"polar": False}, {"entropy_coding": False}, {"bits": 12}, {"bases": 10}):
        res = sac.encode_with_details(faces, frames[:20], mode="paper", backend="cpu", **opts)
        _, dec = sac.decode(res.data, backend="cpu")
        assert np.array_equal(dec, res.reconstruction), opts
        if "entropy_coding" in opts:
            assert len(res.data) > len(sample_encoded.data)
            assert np.array_equal(dec, sample_encoded.reconstruction)  # coding is lossless


def test_truncated_stream_yields_the_frames_before_the_damage(sample_encoded):
    data, recon, _ = sample_encoded
    secs = _sections(data)
    cut = secs[6][0] + 20  # inside frame 5's section
    dec = sac.Decoder(data[:cut], backend="cpu")
    got = [dec.next_frame() for _ in range(5)]
    assert all(np.array_equal(g, r) for g, r in zip(got, recon[:5]))
    with pytest.raises(sac.TruncatedStreamError, match="frame 5"):
        dec.next_frame()
    with pytest.raises(sac.TruncatedStreamError):
        sac.decode(data[:cut], backend="cpu")


def test_damaged_and_foreign_streams_raise_clear_errors(sample_encoded):
    data = sample_encoded.data
    with pytest.raises(sac.UnsupportedVersionError, match="magic"):
        sac.decode(b"not a stream at all, just some bytes", backend="cpu")
    bad = bytearray(data)
    bad[_sections(data)[3][0] + 30] ^= 0xFF
    with pytest.raises(sac.ChecksumMismatchError):
        sac.decode(bytes(bad), backend="cpu")
    with pytest.raises(sac.CorruptStreamError, match="trailing"):
        sac.decode(data + b"\0", backend="cpu")
    with pytest.raises(TypeError):
        sac.decode("a str is not a stream")


def test_encoder_rejects_bad_input_with_a_message():
    faces, frames = bending_sheet(8, 3)
    with pytest.raises(sac.BadMeshError, match="frame 1"):
        f = frames.copy()
        f[1, 4, 2] = np.nan
        sac.encode(faces, f, bases=5, mode="paper", backend="cpu")
    with pytest.raises(ValueError, match="faces"):
        sac.encode(faces + 1000, frames, bases=5, mode="paper", backend="cpu")
    with pytest.raises(sac.InvalidArgumentError, match="bases"):
        sac.encode(faces, frames, bases=10000, mode="paper", backend="cpu")
    with pytest.raises(ValueError, match="frames"):
        sac.encode(faces, frames[..., :2], backend="cpu")


def test_several_components_each_with_an_anchor():
    f1, v1 = bumpy_blob()
    f2, v2 = icosphere(2)
    faces = np.concatenate([f1, f2 + len(v1)])
    v = np.concatenate([v1, v2 * 0.5 + [3, 0, 0]])
    frames = []
    for i in range(6):
        a = v[:len(v1)] @ rotation([0, 0, 1], 0.1 * i).T
        b = v[len(v1):] + [0, 0.1 * i, 0]
        frames.append(np.concatenate([a, b]))
    frames = np.array(frames, dtype=np.float32)
    res = sac.encode_with_details(faces, frames, bases=20, mode="paper", backend="cpu")
    assert sac.info(res.data)["ncomponents"] == 2
    _, dec = sac.decode(res.data, backend="cpu")
    assert sac.kg_error(frames, dec) < 0.5


@pytest.mark.parametrize("name", ["horse_collapse", "pdance", "pjump", "cloth_vellum_drape", "chickencrossing"])
def test_shared_animations_round_trip(name):
    d = np.load(shared_data_path(name + ".npz"))
    faces, frames = d["faces"], d["frames"][:6]
    res = sac.encode_with_details(faces, frames, mode="paper", backend="cpu")
    _, dec = sac.decode(res.data, backend="cpu")
    assert np.array_equal(dec, res.reconstruction)
    assert np.all(np.isfinite(dec))
    assert sac.kg_error(frames, dec) < 20


def test_command_line_encode_info_decode_eval(tmp_path):
    faces, frames = bending_sheet(10, 4)
    src = tmp_path / "in.npz"
    sac.save(src, faces, frames)
    run = lambda *a: subprocess.run([sys.executable, "-m", "sac", "-q", *a], capture_output=True, text=True)
    out = run("encode", str(src), str(tmp_path / "a.sac"), "--mode", "paper", "--bases", "8", "--backend", "cpu")
    assert out.returncode == 0, out.stderr
    again = run("encode", str(src), str(tmp_path / "a.sac"), "--bases", "8")
    assert again.returncode != 0 and "exists" in again.stderr
    info = run("info", str(tmp_path / "a.sac"))
    assert info.returncode == 0 and "bpvf" in info.stdout and "nframes          4" in info.stdout
    dec = run("decode", str(tmp_path / "a.sac"), str(tmp_path / "out.npz"), "--backend", "cpu")
    assert dec.returncode == 0, dec.stderr
    ev = run("eval", str(src), str(tmp_path / "out.npz"))
    assert ev.returncode == 0 and "KG" in ev.stdout and "STED" in ev.stdout
    help_ = subprocess.run([sys.executable, "-m", "sac", "--help"], capture_output=True, text=True)
    assert all(c in help_.stdout for c in ("encode", "decode", "info", "eval", "demo"))


# ---------------------------------------------------------------- the predictive mode (default)

def test_predictive_is_the_default_and_round_trips_bit_for_bit(sample):
    faces, frames = sample
    res = sac.encode_with_details(faces, frames[:15], backend="cpu")
    info = sac.info(res.data)
    assert info["mode"] == "predictive" and info["grid_step"] > 0
    _, dec = sac.decode(res.data, backend="cpu")
    assert np.array_equal(dec, res.reconstruction)
    # the error has a hard bound, in every frame (it does not accumulate): the encoder aims at
    # most 3 steps from the input, and the dead zone adds at most 0.6 step per local axis in
    # P-frames, 1.5 in B-frames and 2.1 in those no frame refers to (sac.h)
    err = np.linalg.norm(dec.astype(np.float64) - frames[:15], axis=2).max(axis=1)
    slack = (1 + 1e-6), 8 * np.finfo(np.float32).eps * np.abs(frames).max()
    anchors = [f for f in range(15) if f % 8 == 0 or f == 14]
    dz = (2 * 0.6 ** 2 + 0.75 ** 2) ** 0.5  # the P dead zone per local axis: tangents, normal
    p_bound = info["grid_step"] * (3 + dz) * slack[0] + slack[1]
    b_bound = info["grid_step"] * (3 + 2.5 * dz) * slack[0] + slack[1]
    leaf_bound = info["grid_step"] * (3 + 3.5 * dz) * slack[0] + slack[1]
    assert info["gop"] == 8
    assert err[anchors].max() <= p_bound
    assert err[[2, 4, 6]].max() <= b_bound  # the B-frames of group 0 that frames 1, 3, 5, 7 refer to
    assert err.max() <= leaf_bound
    assert sac.encode(faces, frames[:15], backend="cpu") == res.data


def test_predictive_rigid_motion_costs_far_less_than_noise():
    faces, v = bumpy_blob()
    rigid = rigid_animation(faces, v, t=12)
    rng = np.random.default_rng(3)
    noisy = rigid + rng.normal(scale=0.02, size=rigid.shape).astype(np.float32)
    a = sac.info(sac.encode(faces, rigid, backend="cpu"))["bpvf_pframes"]
    b = sac.info(sac.encode(faces, noisy, backend="cpu"))["bpvf_pframes"]
    assert a < 0.5 * b, (a, b)


@pytest.mark.parametrize("target", [{"target_sted": 0.01}, {"target_kg": 0.05}, {"target_bpvf": 3.0}])
def test_rate_control_meets_its_target_within_ten_percent(sample, target):
    faces, frames = sample
    res = sac.encode_with_details(faces, frames[:20], backend="cpu", **target)
    (name, value), = target.items()
    if name == "target_sted":
        got = sac.sted(faces, frames[:20], res.reconstruction)
    elif name == "target_kg":
        got = sac.kg_error(frames[:20], res.reconstruction)
    else:
        got = sac.info(res.data)["bpvf"]
    assert 0.9 * value <= got <= value, (name, value, got, res.stats["rate_iterations"])
    # the secant search stops at a pass within 1.5 %; where it finds none in 10 passes (of a
    # search: error targets search once per drift cap), or its bracket narrows below 2 % of the
    # step, it keeps the smallest stream within 10 % (rate_control.c); on this clip the first
    # or the second holds
    assert got >= 0.985 * value or res.stats["rate_iterations"] >= 10, (name, value, got, res.stats["rate_iterations"])


def test_rate_control_meets_both_error_targets(sample):
    # one STED target alone overshoots KG here: both together give the largest step that
    # meets both, the binding one within 10 %
    faces, frames = sample[0], sample[1][:20]
    one = sac.encode_with_details(faces, frames, backend="cpu", target_sted=0.01)
    kg_one = sac.kg_error(frames, one.reconstruction)
    target_kg = 0.5 * kg_one
    res = sac.encode_with_details(faces, frames, backend="cpu", target_sted=0.01, target_kg=target_kg)
    kg, sted = sac.kg_error(frames, res.reconstruction), sac.sted(faces, frames, res.reconstruction)
    assert kg <= target_kg and sted <= 0.01, (kg, sted)
    assert max(kg / target_kg, sted / 0.01) >= 0.9, (kg, sted, res.stats["rate_iterations"])
    with pytest.raises(sac.InvalidArgumentError, match="target_bpvf"):
        sac.encode(faces, frames, backend="cpu", target_kg=1.0, target_bpvf=2.0)


@pytest.mark.parametrize("kg_factor", [0.7, 3.0])
def test_both_error_targets_choose_the_drift_cap(sample, kg_factor):
    # with both targets and the default cap the encoder also searches with no cap where STED
    # binds and, where KG binds, with a cap of 1.5, and keeps the smallest stream: no cap wins
    # where KG has room
    # (measured here, libsac 0.7.1: 24669 bytes against 24993 with the cap of 3), 1.5 where KG
    # binds (25684 against 27231; no cap: 29733)
    faces, x = sample[0], sample[1][::5]
    kg = sac.kg_error(x, sac.encode_with_details(faces, x, backend="cpu", target_sted=0.03).reconstruction)
    targets = dict(target_sted=0.03, target_kg=kg_factor * kg)
    res = sac.encode_with_details(faces, x, backend="cpu", **targets)
    capped = sac.encode(faces, x, backend="cpu", drift_max=3.0, **targets)
    assert sac.kg_error(x, res.reconstruction) <= targets["target_kg"]
    assert sac.sted(faces, x, res.reconstruction) <= 0.03
    assert len(res.data) < len(capped), (len(res.data), len(capped))
    if kg_factor < 1:  # KG binds
        uncapped = sac.encode(faces, x, backend="cpu", drift_max=float("inf"), **targets)
        assert len(uncapped) > len(capped), (len(uncapped), len(capped))
        # the stream meets the bound of the cap of 1.5 (sac.h: drift_max + 3.97 steps in
        # B-frames; the step is in mean edge lengths of frame 0), which one coded with 3 breaks
        unit = np.mean(np.linalg.norm(x[0][faces] - x[0][np.roll(faces, 1, axis=1)], axis=2))
        worst = np.abs(res.reconstruction.astype(np.float64) - x).max() / (res.stats["step"] * unit)
        assert worst <= 1.5 + 3.97, worst


def test_predictive_iframes_and_seek(sample):
    faces, frames = sample
    res = sac.encode_with_details(faces, frames[:12], iframe_period=4, backend="cpu")
    dec = sac.Decoder(res.data, backend="cpu")
    for f in (9, 2, 11, 4):
        dec.seek(f)
        assert np.array_equal(dec.next_frame(), res.reconstruction[f])


def test_predictive_beats_the_paper_mode_at_the_papers_own_sted(sample):
    # measured on the whole sample: paper 5.4 bpvf, KG 11.4 %, STED 0.0128; predictive at that
    # STED 3.2 bpvf, KG 0.08 %. (At the paper's KG alone the paper mode is cheaper: its error is a
    # slow global drift that KG weighs and STED does not.)
    faces, frames = sample
    paper = sac.encode_with_details(faces, frames, mode="paper", backend="cpu")
    sted = sac.sted(faces, frames, paper.reconstruction)
    pred = sac.encode_with_details(faces, frames, target_sted=sted, backend="cpu")
    assert sac.sted(faces, frames, pred.reconstruction) <= sted
    assert sac.kg_error(frames, pred.reconstruction) < sac.kg_error(frames, paper.reconstruction)
    assert len(pred.data) < len(paper.data)


def test_a_sheet_half_in_its_plane_decodes_to_the_reconstructions_bytes_zeros_signed():
    """A sheet turning and sliding in z = 0 while its other half lifts out of the plane: the
    flat half's predicted z are exact zeros and most of its residuals are zero, the lifted
    half's residuals are off the plane too. The decoder's shortcut for a zero residual (which
    skips the local frame) must leave every coordinate, a zero's sign included, as the
    encoder's reconstruction has it."""
    faces, pos = grid(16)
    frames = []
    for i in range(12):
        f = pos @ rotation([0, 0, 1], 0.04 * i).T + [0.01 * i, 0.002 * i * i, 0]
        f[:, 2] = np.maximum(pos[:, 0] - 0.5, 0) * 0.4 * np.sin(0.3 * i)
        frames.append(f)
    frames = np.array(frames, dtype=np.float32)
    res = sac.encode_with_details(faces, frames, backend="cpu")
    _, dec = sac.decode(res.data, backend="cpu")
    assert dec.tobytes() == res.reconstruction.tobytes()
    z = dec[1:, :, 2]
    assert np.count_nonzero(z == 0) > 0 and np.count_nonzero(z) > 0  # both halves are there
