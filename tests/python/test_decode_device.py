"""The predictive decoder's pass 2 (each vertex's prediction and residual) on the OpenCL
device, kernels/predict.cl, against the C path: the same bits for every frame, on 1, 2 and 7
threads, frame by frame, by ranges, after seeks, over a long animation with every kind of
prediction (B-frames, mixes of further references, the post-filter after it), and on every
prefix of a stream. Under "auto" pass 2 stays on the C path, and the context says so. Skipped without an OpenCL device with cl_khr_fp64. The kernel against
sac__pred_reconstruct, double for double, is tests/c/test_opencl_predict.c."""
import numpy as np
import pytest

import sac
from conftest import check_every_prefix, make_animation

SAMPLE = __import__("pathlib").Path(sac.__file__).parent / "data" / "cloth_vellum_drape.npz"


def device():
    devices = [b for b in sac.backends() if b.startswith("opencl:")]
    if not devices:
        pytest.skip("no OpenCL device")
    with sac.Context(backend=devices[0]) as ctx:
        if "cl_khr_fp64" in ctx.backend:
            pytest.skip("the OpenCL device has no cl_khr_fp64")
    return devices[0]


def frames_on(data, backend, threads):
    with sac.Context(backend=backend, threads=threads) as ctx:
        dec = sac.Decoder(data, context=ctx)
        where = dec.backend
        out = np.stack([dec.next_frame().copy() for _ in range(dec.nframes)])
        mid = dec.nframes // 2
        rng = dec.decode_range(mid, dec.nframes - mid)
        dec.seek(mid + 1)
        again = dec.next_frame().copy()
        dec.close()
    return where, out, rng, again


def check_alike(data, threads=(1, 2, 7)):
    dev = device()
    _, ref, _, _ = frames_on(data, "cpu", 1)
    mid = len(ref) // 2
    for th in threads:
        where, got, rng, again = frames_on(data, dev, th)
        assert where.startswith("opencl:"), where
        assert got.tobytes() == ref.tobytes(), "frames differ on %d threads" % th
        assert rng.tobytes() == ref[mid:].tobytes(), "a range differs on %d threads" % th
        assert again.tobytes() == ref[mid + 1].tobytes(), "a seek differs on %d threads" % th
    return ref


def test_sample_decodes_on_the_device_to_the_c_paths_bits():
    with np.load(SAMPLE) as z:
        faces, frames = z["faces"], z["frames"][:24]
    res = sac.encode_with_details(faces, frames, backend="cpu")
    ref = check_alike(res.data)
    assert np.array_equal(ref, res.reconstruction)


def test_a_long_animation_does_not_drift_on_the_device():
    """240 frames: B-frames, mixes of further references, the post-filter; the device's
    frames are the encoder's reconstruction, bit for bit, to the last frame."""
    faces, frames = make_animation(nx=14, ny=11, t=240, seed=5)
    res = sac.encode_with_details(faces, frames, backend="cpu", mixed_refs=3)
    info = sac.info(res.data)
    assert info["mixed_refs"] == 3 and info["temporal_filter"]
    ref = check_alike(res.data, threads=(1, 2))
    assert np.array_equal(ref, res.reconstruction)


def test_every_prefix_decodes_on_the_device_as_on_the_c_path():
    faces, frames = make_animation(nx=9, ny=7, t=20, seed=3)
    res = sac.encode_with_details(faces, frames, backend="cpu", mixed_refs=2)
    check_every_prefix(res.data, res.reconstruction, cuts=120, backend=device())


def test_auto_keeps_pass_2_on_the_c_path():
    dev = device()
    data = sac.encode(*make_animation(t=8), backend="cpu")
    with sac.Context(backend="auto") as ctx:
        if not ctx.backend.startswith("opencl:"):
            pytest.skip("auto picks no OpenCL device here (SAC_OPENCL=0?)")
        assert "the predictive decoder runs on the C path" in ctx.backend
        dec = sac.Decoder(data, context=ctx)
        assert dec.backend == "cpu"
        dec.close()
    with sac.Context(backend=dev) as ctx:  # named, the same device takes pass 2
        dec = sac.Decoder(data, context=ctx)
        assert dec.backend.startswith("opencl:")
        dec.close()


def test_decoders_on_two_threads_share_one_device_context():
    """One context, one decoder per Python thread (cffi lets go of the GIL in the calls): the
    device's queue is shared, each decoder's state its own; every frame as on the C path."""
    import threading
    dev = device()
    faces, frames = make_animation(nx=12, ny=9, t=30, seed=8)
    data = sac.encode(faces, frames, backend="cpu", mixed_refs=2)
    _, ref, _, _ = frames_on(data, "cpu", 1)
    got, errors = {}, []
    with sac.Context(backend=dev, threads=2) as ctx:
        def play(i):
            try:
                dec = sac.Decoder(data, context=ctx)
                got[i] = np.stack([dec.next_frame().copy() for _ in range(dec.nframes)])
                dec.close()
            except Exception as exc:  # noqa: BLE001 - reported below
                errors.append(exc)
        ts = [threading.Thread(target=play, args=(i,)) for i in range(3)]
        for t in ts:
            t.start()
        for t in ts:
            t.join()
    assert not errors, errors
    assert all(got[i].tobytes() == ref.tobytes() for i in range(3))


def test_without_the_post_filter_the_device_gives_the_c_paths_bits():
    """postfilter=False on the device (pass 2 there): the C path's frames as decoded."""
    dev = device()
    with np.load(SAMPLE) as z:
        faces, frames = z["faces"], z["frames"][20:44]  # the drape: frames the filter moves
    data = sac.encode(faces, frames, step=0.05, backend="cpu")
    _, ref = sac.decode(data, backend="cpu", threads=1, postfilter=False)
    _, on = sac.decode(data, backend="cpu", threads=1)
    assert not np.array_equal(ref, on)
    for th in (1, 2):
        _, got = sac.decode(data, backend=dev, threads=th, postfilter=False)
        assert got.tobytes() == ref.tobytes(), th
