"""The predictive mode's local fits (format 1.2, libsac/src/predictive/predict.c): each
inter-coded frame names the fit its vertices are predicted with (0: rigid, 1..3: affine with a
ridge toward the rigid rotation), and the encoder keeps the one that codes the frame smallest."""
import numpy as np
import pytest

import sac
from conftest import grid_sheet, stream_recrc, stream_sections

INTER = (3, 6, 7)  # PFRAME, BFRAME, RFRAME


def stretching_sheet(g=14, t=9):
    """A bumpy g x g sheet under a growing, non-rigid affine map (stretch and shear) plus a
    rotation: a local rigid fit cannot follow it, an affine one can."""
    faces, u, v = grid_sheet(g)
    rest = np.stack([u, v, 0.05 * np.sin(7 * u) * np.cos(5 * v)], axis=1)
    frames = []
    for f in range(t):
        s = 0.06 * f
        A = np.array([[1 + s, 0.5 * s, 0], [0, 1 - 0.4 * s, 0.2 * s], [0, 0, 1]])
        c, si = np.cos(0.1 * f), np.sin(0.1 * f)
        R = np.array([[c, -si, 0], [si, c, 0], [0, 0, 1]])
        frames.append(rest @ (R @ A).T + [0.02 * f, 0, 0])
    return faces, np.array(frames, dtype=np.float32)


MIX = 0x10  # format 1.6: the fit byte's flag, the frame mixes its further references in


def fit_bytes(data):
    """The fit byte of every inter-coded frame (after its u32 frame index), with its offset."""
    return [(at + 12, data[at + 12]) for at, typ, _ in stream_sections(data) if typ in INTER]


def test_affine_motion_costs_far_less_with_the_affine_fits():
    faces, frames = stretching_sheet()
    rigid = sac.encode_with_details(faces, frames, step=0.002, fits=1, backend="cpu")
    every = sac.encode_with_details(faces, frames, step=0.002, backend="cpu")
    # the affine fits follow the stretch (a wrong ridge solve would not): the inter-coded
    # frames cost about 0.38 of the rigid fit's (measured)
    inter = [sum(length for _, typ, length in stream_sections(r.data) if typ in INTER) for r in (every, rigid)]
    assert inter[0] < 0.55 * inter[1], inter
    assert all(b & ~MIX in (0, 4) for _, b in fit_bytes(rigid.data))  # fit 0 of either family (format 2.1)
    assert any(b & ~MIX > 0 for _, b in fit_bytes(every.data))
    for res in (rigid, every):
        _, dec = sac.decode(res.data, backend="cpu")
        assert np.array_equal(dec, res.reconstruction)
        # the error bound of sac.h holds whichever fit predicted the vertex
        unit = np.mean([np.linalg.norm(frames[0][faces[:, i]] - frames[0][faces[:, (i + 1) % 3]], axis=1).mean()
                        for i in range(3)])
        err = np.linalg.norm(dec.astype(np.float64) - frames, axis=2).max()
        assert err <= 7.0 * 0.002 * unit * 1.0001, err / (0.002 * unit)


def test_each_inter_coded_frame_names_a_fit():
    faces, frames = stretching_sheet(t=12)
    data = sac.encode(faces, frames, step=0.01, gop=4, iframe_period=6, backend="cpu")
    fits = fit_bytes(data)
    assert len(fits) >= 9 and all(b & ~MIX < 8 for _, b in fits), fits  # format 2.1: 0..7


@pytest.mark.parametrize("value", [8, 255])  # 4..7 are format 2.1's fits toward the identity
def test_a_fit_byte_out_of_range_is_refused(value):
    faces, frames = stretching_sheet(t=5)
    res = sac.encode_with_details(faces, frames, step=0.01, gop=1, backend="cpu")
    data = bytearray(res.data)
    sections = [s for s in stream_sections(data) if s[1] in INTER]
    at, typ, length = sections[1]  # frame 2's P-frame
    data[at + 12] = value
    stream_recrc(data, at, length)
    d = sac.Decoder(bytes(data), backend="cpu")
    for f in range(2):
        assert np.array_equal(d.next_frame(), res.reconstruction[f])
    with pytest.raises(sac.CorruptStreamError, match="local fit"):
        d.next_frame()
    d.close()


def test_another_valid_fit_decodes_other_frames_without_harm():
    # the fit byte only changes the prediction: the residuals then land elsewhere, but the
    # decoder stays within the grid and the stream's bounds
    faces, frames = stretching_sheet(t=5)
    res = sac.encode_with_details(faces, frames, step=0.01, gop=1, backend="cpu")
    for _, (off, b) in enumerate(fit_bytes(res.data)):
        data = bytearray(res.data)
        data[off] = (b + 1) % 4
        at = [s for s in stream_sections(data) if s[0] + 12 == off][0]
        stream_recrc(data, at[0], at[2])
        _, dec = sac.decode(bytes(data), backend="cpu")
        assert np.isfinite(dec).all()
        assert not np.array_equal(dec, res.reconstruction)


def test_fits_out_of_range_is_refused():
    faces, frames = stretching_sheet(t=3)
    with pytest.raises(sac.InvalidArgumentError, match="fits"):
        sac.encode(faces, frames, fits=5, backend="cpu")
    with pytest.raises(ValueError, match="fits"):
        sac.encode(faces, frames, fits=-1, backend="cpu")
