"""Format 1.8's temporal post-filter (libsac/src/predictive/postfilter.c): after each segment
(anchor a, exclusive, to anchor b) is decoded, every frame is pulled toward an estimate made
from the segment's other frames, each carried onto it by each vertex's 1-ring fit, as far as
the encoder says in the segment's FILTER section (kappa / 16 per frame and pass; GRID's filter
byte gives the passes, 2 from libsac 0.9.0). The filter is out of the loop: the frame sections
are those of an unfiltered stream, and only the output moves."""
import numpy as np
import pytest

import sac
from conftest import check_every_prefix, stream_recrc, stream_sections

FILTER = 8
GRID = 5
ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "python" / "sac" / "data" / "cloth_vellum_drape.npz"
RIDGE = 0.3


@pytest.fixture(scope="module")
def sample():
    return sac.load(SAMPLE)  # 60 frames: the cloth falls, then drapes


@pytest.fixture(scope="module")
def pair(sample):
    """The sample at one step with the filter and without, at decode_speed 0: the filter's two
    passes (level 1, the default, keeps one)."""
    faces, frames = sample
    on = sac.encode_with_details(faces, frames, step=0.05, decode_speed=0, backend="cpu")
    off = sac.encode_with_details(faces, frames, step=0.05, decode_speed=0, temporal_filter=False, backend="cpu")
    return on, off


def filter_sections(data):
    """{b: (a, kappas)} of every FILTER section: the segment (a, b] and its frames' bytes,
    kappas[p][i] frame a + 1 + i's in pass p."""
    passes = sac.info(data)["temporal_filter"]
    out = {}
    for at, typ, length in stream_sections(data):
        if typ == FILTER:
            b = int.from_bytes(data[at + 8:at + 12], "little")
            flat = list(data[at + 12:at + 8 + length])
            n = len(flat) // passes
            out[b] = (b - n, [flat[p * n:(p + 1) * n] for p in range(passes)])
    return out


# --- the plain reference (numpy), written from doc/format.md's FILTER section -------------

def rings(faces, n):
    """Each vertex's first 16 neighbours in ascending order, padded (mask)."""
    nb = [set() for _ in range(n)]
    for f in faces:
        for c in range(3):
            nb[f[c]].update((int(f[(c + 1) % 3]), int(f[(c + 2) % 3])))
    ring = [sorted(s)[:16] for s in nb]
    width = max(len(r) for r in ring)
    idx = np.zeros((n, width), np.int64)
    mask = np.zeros((n, width))
    for v, r in enumerate(ring):
        idx[v, :len(r)] = r
        mask[v, :len(r)] = 1
    return idx, mask


def normals(faces, x):
    cr = np.cross(x[faces[:, 1]] - x[faces[:, 0]], x[faces[:, 2]] - x[faces[:, 0]])
    nrm = np.zeros_like(x)
    for k in range(3):
        np.add.at(nrm, faces[:, k], cr)
    ln = np.linalg.norm(nrm, axis=1, keepdims=True)
    return np.where(ln > 0, nrm / np.where(ln > 0, ln, 1), 0)


def ring_fit(idx, mask, p, q, n_p, n_q):
    """v carried by the affine fit of its ring from p to q, the normal pulled along; nan where
    the fit does not exist."""
    cnt = mask.sum(1)
    m = mask[..., None]
    pc = (p[idx] * m).sum(1) / cnt[:, None]
    qc = (q[idx] * m).sum(1) / cnt[:, None]
    da, db = (p[idx] - pc[:, None]) * m, (q[idx] - qc[:, None]) * m
    P = np.einsum("nki,nkj->nij", da, da)
    H = np.einsum("nki,nkj->nij", db, da)
    lam = RIDGE * np.trace(P, axis1=1, axis2=2) / 3
    P = P + lam[:, None, None] * np.einsum("ni,nj->nij", n_p, n_p)
    H = H + lam[:, None, None] * np.einsum("ni,nj->nij", n_q, n_p)
    ok = (cnt >= 3) & (np.linalg.det(P) > 0)
    J = np.einsum("nij,njk->nik", H, np.linalg.inv(np.where(ok[:, None, None], P, np.eye(3))))
    ok &= (J ** 2).sum((1, 2)) <= 48
    out = qc + np.einsum("nij,nj->ni", J, p - pc)
    out[~ok] = np.nan
    return out


def window(a, b, f):
    return [f + o for o in (-1, 1, -2, 2, -4, 4) if a <= f + o <= b]


def estimate(faces, idx, mask, frames, a, b, f):
    """frames: {frame: positions (f64)} of the segment as the pass reads them."""
    cur = frames[f]
    fits = [ring_fit(idx, mask, frames[s], cur, normals(faces, frames[s]), normals(faces, cur)) for s in window(a, b, f)]
    fits = np.array(fits)
    used = (~np.isnan(fits[..., 0])).sum(0)
    est = np.nansum(fits, 0) / np.maximum(used, 1)[:, None]
    return np.where(used[:, None] > 0, est, cur)


# --- tests -------------------------------------------------------------------------------

def test_the_filter_only_adds_filter_sections(pair):
    on, off = pair
    assert sac.info(on.data)["temporal_filter"] == 2 and sac.info(off.data)["temporal_filter"] == 0
    assert (sac.info(on.data)["version_major"], sac.info(on.data)["version_minor"]) == (2, 1)
    s_on = [(typ, on.data[at:at + 12 + length]) for at, typ, length in stream_sections(on.data) if typ not in (GRID, FILTER)]
    s_off = [(typ, off.data[at:at + 12 + length]) for at, typ, length in stream_sections(off.data) if typ != GRID]
    assert s_on == s_off, "the frame sections are the unfiltered stream's: the filter is out of the loop"
    segs = filter_sections(on.data)
    assert segs and not filter_sections(off.data)
    t = len(on.reconstruction)
    assert sorted(f for a, k in segs.values() for f in range(a + 1, a + 1 + len(k[0]))) == list(range(1, t))
    assert np.array_equal(on.reconstruction[0], off.reconstruction[0])


def test_the_decoder_matches_the_plain_reference(sample, pair):
    """Each pass pulls every frame of the segment toward the numpy estimate from the last pass's
    frames (frame a: as decoded) by the stream's kappa; the output is the last pass's
    (tolerance: 1e-4 of the mean edge length; the reference starts from the float32 output of
    the unfiltered stream). And the encoder's kappas are the least-squares ones, rounded."""
    faces, frames = sample
    on, off = pair
    un = off.reconstruction.astype(np.float64)
    idx, mask = rings(faces, frames.shape[1])
    edge = np.mean(np.linalg.norm(frames[0][faces[:, 1]] - frames[0][faces[:, 0]], axis=1))
    pulled = 0
    for b, (a, kappas) in filter_sections(on.data).items():
        cur = {f: un[f] for f in range(a, b + 1)}
        for ks in kappas:
            new = {a: un[a]}
            for f, k in zip(range(a + 1, b + 1), ks):
                est = estimate(faces, idx, mask, cur, a, b, f)
                new[f] = cur[f] + k / 16 * (est - cur[f])
                d = est - cur[f]
                if np.sum(d * d) < 1e-6 * edge ** 2 * d.size:  # at rest: the estimate is the frame, any kappa
                    continue
                best = np.sum(d * (frames[f] - cur[f])) / np.sum(d * d)
                assert abs(k - np.clip(16 * best, 0, 16)) <= 0.5 + 1e-2, (f, k, 16 * best)
                pulled += k > 0
            cur = new
        for f in range(a + 1, b + 1):
            assert np.max(np.abs(on.reconstruction[f] - cur[f])) < 1e-4 * edge, f
    assert pulled > 20, "on the sample most moving frames are pulled"


def test_the_filter_lowers_the_error_for_a_few_bytes(sample, pair):
    faces, frames = sample
    on, off = pair
    err_on = sac.sted(faces, frames, on.reconstruction), sac.kg_error(frames, on.reconstruction)
    err_off = sac.sted(faces, frames, off.reconstruction), sac.kg_error(frames, off.reconstruction)
    assert err_on[0] < 0.98 * err_off[0] and err_on[1] <= err_off[1]  # measured: STED 0.01083 against 0.01130
    segs = filter_sections(on.data)
    assert len(on.data) - len(off.data) == sum(12 + 4 + 2 * len(k[0]) for _, k in segs.values())  # GRID: 40 bytes in both


def test_decoding_seeking_and_streaming_give_the_reconstruction(sample):
    faces, frames = sample
    res = sac.encode_with_details(faces, frames[20:40], step=0.05, gop=4, iframe_period=8, decode_speed=0, backend="cpu")
    _, dec = sac.decode(res.data)
    assert np.array_equal(dec, res.reconstruction)
    d = sac.Decoder(res.data, backend="cpu")
    for f in (13, 3, 8, 19, 0, 9, 16, 15):
        d.seek(f)
        assert np.array_equal(d.next_frame(), res.reconstruction[f]), f
    d.close()
    segs = filter_sections(res.data)
    for b in (8, 16):  # frames coded on their own stay as decoded
        assert segs[b][1][0][-1] == 0 and segs[b][1][1][-1] == 0
    check_every_prefix(res.data, res.reconstruction, cuts=60)


def edit(data, at, offset, value):
    b = bytearray(data)
    length = int.from_bytes(b[at + 4:at + 8], "little")
    b[at + 8 + offset] = value
    stream_recrc(b, at, length)
    return bytes(b)


def test_hostile_filter_bytes_are_refused(pair):
    on, _ = pair
    secs = stream_sections(on.data)
    at = next(at for at, typ, _ in secs if typ == FILTER)
    bad = edit(on.data, at, 4, 17)  # the first frame's strength: 0..16
    with pytest.raises(sac.CorruptStreamError, match="filter strength 17"):
        sac.decode(bad)
    bad = edit(on.data, at, 0, 5)  # names another segment
    with pytest.raises(sac.CorruptStreamError, match="FILTER section is not theirs"):
        sac.decode(bad)
    grid = secs[0][0]
    with pytest.raises(sac.CorruptStreamError, match="filter byte is 4"):
        sac.decode(edit(on.data, grid, 39, 4))
    # a 1.7 header with a 40-byte GRID
    b = bytearray(on.data)
    b[8], b[10] = 1, 7
    import zlib
    b[60:64] = zlib.crc32(bytes(b[:60])).to_bytes(4, "little")
    with pytest.raises(sac.CorruptStreamError, match="40-byte GRID section in a format 1.7"):
        sac.decode(bytes(b))


def test_a_missing_filter_section_stops_decoding_before_its_segment(pair):
    on, _ = pair
    secs = stream_sections(on.data)
    fil = [(at, length) for at, typ, length in secs if typ == FILTER]
    at, length = fil[1]  # the second segment's
    cut = on.data[:at] + on.data[at + 12 + length:]
    a = filter_sections(on.data)[int.from_bytes(on.data[at + 8:at + 12], "little")][0]
    d = sac.Decoder(cut, backend="cpu")
    for f in range(a + 1):
        assert np.array_equal(d.next_frame(), on.reconstruction[f])
    with pytest.raises(sac.CorruptStreamError, match="FILTER section"):
        d.next_frame()
    d.close()


def test_temporal_filter_takes_a_bool(sample):
    faces, frames = sample
    with pytest.raises(ValueError, match="temporal_filter"):
        sac.encode(faces, frames[:3], temporal_filter=1)


@pytest.mark.parametrize("threads", [1, 3])
def test_without_its_filter_the_decoder_gives_the_unfiltered_streams_frames(pair, threads):
    """The frame sections of the filtered stream are the unfiltered one's, so decoding it with
    postfilter=False gives that stream's reconstruction bit for bit, by next_frame and by
    decode_range, on any thread count; the frames coded alone are the same with it on."""
    on, off = pair
    _, dec = sac.decode(on.data, backend="cpu", threads=threads, postfilter=False)
    assert dec.tobytes() == off.reconstruction.tobytes()
    assert not np.array_equal(dec, on.reconstruction)  # the filter moved something
    d = sac.Decoder(on.data, backend="cpu", threads=threads, postfilter=False)
    assert d.postfilter is False
    assert d.decode_range(5, 20).tobytes() == off.reconstruction[5:25].tobytes()
    d.close()


def test_the_filter_switches_at_any_frame_without_drift(pair):
    """Off for a while, then on, then off: each frame is the one a decoder created with the
    setting of its call gives (the filter is never a reference), seeks included."""
    on, off = pair
    d = sac.Decoder(on.data, backend="cpu", threads=1)
    t = len(on.reconstruction)
    for f in range(t):
        d.postfilter = (f // 7) % 2 == 1
        want = on.reconstruction if d.postfilter else off.reconstruction
        assert np.array_equal(d.next_frame(), want[f]), f
    d.postfilter = False
    d.seek(13)
    assert np.array_equal(d.next_frame(), off.reconstruction[13])
    d.postfilter = True
    d.seek(13)
    assert np.array_equal(d.next_frame(), on.reconstruction[13])
    with pytest.raises(TypeError, match="postfilter"):
        d.postfilter = 2
    d.close()


def test_the_cli_decodes_without_the_filter(tmp_path, pair):
    on, off = pair
    src = tmp_path / "a.sac"
    src.write_bytes(on.data)
    from sac import cli
    assert cli.main(["--quiet", "decode", str(src), str(tmp_path / "a.npz"), "--no-postfilter", "--backend", "cpu"]) == 0
    _, frames = sac.load(tmp_path / "a.npz")
    assert frames.tobytes() == off.reconstruction.tobytes()
