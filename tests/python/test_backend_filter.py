"""The predictive mode's temporal post-filter on every backend: its estimate (predictive/
postfilter.c) runs on OpenCL (kernels/postfilter.cl, in double) where the device has
cl_khr_fp64, and its arithmetic is part of the format, so a stream decodes to the same bits
on "cpu" and on every "opencl:" backend (tolerance 0), with the filter really pulling frames
(some FILTER strength is not 0). Skips, saying why, without an OpenCL device (CI runs the
suite once that way); the C path alone is covered by test_temporal_filter.py."""
import pathlib

import numpy as np
import pytest

import sac
from conftest import stream_sections

ROOT = pathlib.Path(__file__).resolve().parents[2]
SAMPLE = ROOT / "python" / "sac" / "data" / "cloth_vellum_drape.npz"
FILTER = 8  # the FILTER section's type


def opencl_backends():
    return [b for b in sac.backends() if b.startswith("opencl:")]


def need_opencl():
    if not opencl_backends():
        pytest.skip("no OpenCL device (this run checks the C path alone)")


def filter_strengths(data):
    """Every FILTER strength byte of the stream (each section's payload after its frame index)."""
    out = []
    for at, typ, length in stream_sections(data):
        if typ == FILTER:
            out += list(data[at + 12:at + 8 + length])
    return out


def wave(nx=24, ny=18, nframes=40, seed=3):
    """A generated mesh: a grid whose height travels as a damped wave, with a slow twist, plus
    a little noise so that the filter has something to pull."""
    rng = np.random.default_rng(seed)
    x, y = np.meshgrid(np.linspace(0, 1, nx), np.linspace(0, 0.8, ny))
    base = np.stack([x.ravel(), y.ravel(), np.zeros(nx * ny)], 1)
    faces = []
    for j in range(ny - 1):
        for i in range(nx - 1):
            a = j * nx + i
            faces += [(a, a + 1, a + nx + 1), (a, a + nx + 1, a + nx)]
    frames = []
    for t in range(nframes):
        th = 0.01 * t
        p = base.copy()
        p[:, 2] = 0.08 * np.sin(6 * p[:, 0] - 0.3 * t) * np.exp(-0.02 * t)
        c, s = np.cos(th), np.sin(th)
        p[:, 0], p[:, 1] = c * base[:, 0] - s * base[:, 1], s * base[:, 0] + c * base[:, 1]
        frames.append(p + 0.002 * rng.standard_normal(p.shape))
    return np.array(faces, dtype=np.uint32), np.array(frames, dtype=np.float32)


def check_same_on_every_backend(faces, frames, step):
    data = sac.encode(faces, frames, step=step, backend="cpu")
    assert sac.info(data)["temporal_filter"] > 0
    assert any(filter_strengths(data)), "the encoder chose no filtering: the test would not exercise it"
    _, ref = sac.decode(data, backend="cpu")
    for b in opencl_backends():
        _, got = sac.decode(data, backend=b)
        assert np.array_equal(got, ref), (b, float(np.abs(got.astype(float) - ref).max()))


def test_sample_decodes_to_the_same_bits_on_every_backend():
    need_opencl()
    faces, frames = sac.load(SAMPLE)
    check_same_on_every_backend(faces, frames, 0.05)


def test_generated_mesh_decodes_to_the_same_bits_on_every_backend():
    need_opencl()
    faces, frames = wave()
    check_same_on_every_backend(faces, frames, 0.05)


def test_backend_string_names_the_device():
    need_opencl()
    for b in opencl_backends():
        with sac.Context(backend=b) as ctx:
            assert ctx.backend.startswith("opencl:")
