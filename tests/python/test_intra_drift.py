"""Format 1.3's finer grid for frame 0 and I-frames (GRID intra_shift), and the encoder's drift
cap (sac_encode_options.drift_max)."""
import numpy as np
import pytest

import sac
from conftest import stream_recrc, stream_sections

@pytest.fixture(scope="module")
def sample():
    from test_gop import SAMPLE as path
    return sac.load(path)


#: the P-frames' dead zone, in steps, as a length: 0.6 per tangent axis, 0.75 along the
#: normal (B-frames: 2.5 times that; sac.h)
DZ = (2 * 0.6 ** 2 + 0.75 ** 2) ** 0.5


def grid(data):
    at, typ, length = stream_sections(data)[0]
    assert typ == 5 and length == 40, "GRID: 40 bytes in formats 1.8 and 1.9"
    return at, length


@pytest.mark.parametrize("rel_step", [0.05, 0.2])
def test_frame_0_and_iframes_lie_on_a_finer_grid(sample, rel_step):
    """Frame 0 on a grid 2^shift finer than the step: libsac 0.6.0 writes shift 2, four times
    as fine (0.4.0 and 0.5.0 wrote 1)."""
    shift = 2
    faces, frames = sample
    res = sac.encode_with_details(faces, frames[:7], step=rel_step, iframe_period=4, backend="cpu")
    at, _ = grid(res.data)
    assert res.data[at + 8 + 34] == shift, "intra_shift"
    assert sac.info(res.data)["intra_shift"] == shift
    step = sac.info(res.data)["grid_step"]
    _, dec = sac.decode(res.data, backend="cpu")
    err = np.abs(dec.astype(np.float64) - frames[:7])
    slack = 8 * np.finfo(np.float32).eps * np.abs(frames).max()
    # frame 0 is snapped to step / 2^shift: within half of that per coordinate
    fine = step / 2 ** shift
    assert err[0].max() <= fine / 2 * (1 + 1e-9) + slack
    assert err[0].max() > fine / 4, "the bound is not trivially loose"
    # an I-frame coded on its own lies on the same finer grid; one coded from frame 0 is an
    # inter-coded frame (the RFRAME choice is the encoder's): either way within the P bound
    assert err[4].max() <= step * (3 + DZ) + slack


@pytest.mark.parametrize("offset,value,what", [(34, 9, "intra shift"), (35, 4, "connectivity byte"),
                                               (37, 17, "further references")])
def test_grid_bytes_out_of_range_are_refused(sample, offset, value, what):
    faces, frames = sample
    data = bytearray(sac.encode(faces, frames[:3], backend="cpu"))
    at, length = grid(data)
    data[at + 8 + offset] = value
    stream_recrc(data, at, length)
    with pytest.raises(sac.CorruptStreamError, match=what):
        sac.decode(bytes(data), backend="cpu")


def test_a_grid_section_of_35_bytes_is_refused(sample):
    faces, frames = sample
    data = sac.encode(faces, frames[:3], backend="cpu")
    at, length = grid(data)
    # cut GRID to 35 bytes (no format's length), its framing and crc made right
    body = bytearray(data[:at + 8 + 35] + b"\0\0\0\0" + data[at + 12 + length:])
    body[at + 4:at + 8] = (35).to_bytes(4, "little")
    stream_recrc(body, at, 35)
    with pytest.raises(sac.CorruptStreamError, match="GRID"):
        sac.decode(bytes(body), backend="cpu")


def test_drift_max_bounds_the_error_and_trades_kg_for_bits(sample):
    faces, frames = sample
    x = frames[::5]  # every fifth frame: the drape's first frames barely move
    tight = sac.encode_with_details(faces, x, step=0.1, drift_max=0.25, backend="cpu")
    default = sac.encode_with_details(faces, x, step=0.1, backend="cpu")
    free = sac.encode_with_details(faces, x, step=0.1, drift_max=float("inf"), backend="cpu")
    step = sac.info(tight.data)["grid_step"]
    slack = 8 * np.finfo(np.float32).eps * np.abs(frames).max()
    for res, cap in ((tight, 0.25), (default, 3.0)):
        _, dec = sac.decode(res.data, backend="cpu")
        assert np.array_equal(dec, res.reconstruction)
        err = np.linalg.norm(dec.astype(np.float64) - x, axis=2)
        assert err.max() <= step * (cap + 3.5 * DZ) * (1 + 1e-6) + slack, (cap, err.max() / step)
    # following more of the neighbours' shared error leaves fewer residuals to code (measured:
    # 26690 bytes with no cap, 26837 with 3 steps, 27957 with a quarter step)
    assert len(free.data) < len(default.data) < len(tight.data)
    _, dec = sac.decode(free.data, backend="cpu")
    assert np.isfinite(dec).all() and np.array_equal(dec, free.reconstruction)


@pytest.mark.parametrize("bad", [-1.0, float("nan")])
def test_drift_max_out_of_range_is_refused(sample, bad):
    faces, frames = sample
    with pytest.raises(ValueError, match="drift_max"):
        sac.encode(faces, frames[:3], drift_max=bad, backend="cpu")
