"""Encoding on the context's threads (sac.Context(threads=), the predictive mode): the bundled
sample's stream, reconstruction and statistics are the same with 1, 2 and 3 threads (the rate
control's searches: 1 and 2), on the C backend and on the default one (OpenCL where a device
is present, whose post-filter estimates run on the C table and the pool), at a fixed step (B-frames, mixed references, the
temporal filter, I-frames) and at both error targets; the stream decodes to the
reconstruction."""
import pathlib

import numpy as np
import pytest

import sac

SAMPLE = pathlib.Path(sac.__file__).resolve().parent / "data" / "cloth_vellum_drape.npz"


@pytest.fixture(scope="module")
def cloth():
    with np.load(SAMPLE) as z:
        return (np.ascontiguousarray(z["faces"], dtype=np.int32), np.ascontiguousarray(z["frames"][:12], dtype=np.float32))


def _encode(cloth, backend, threads, options):
    faces, frames = cloth
    with sac.Context(backend, threads=threads) as ctx:
        return sac.encode_with_details(faces, frames, context=ctx, **options)


CASES = {
    "step": dict(step=0.04, gop=8, iframe_period=12, mixed_refs=8, temporal_filter=True),
    "error_targets": dict(target_sted=0.02, target_kg=0.5, reorder=True),
}


@pytest.mark.parametrize("backend", ["cpu", "auto"])
@pytest.mark.parametrize("case", sorted(CASES))
def test_every_thread_count_encodes_the_same_bytes(cloth, backend, case):
    ref = _encode(cloth, backend, 1, CASES[case])
    _, decoded = sac.decode(ref.data, backend="cpu")
    assert np.array_equal(decoded.view(np.uint32), np.ascontiguousarray(ref.reconstruction).view(np.uint32))
    for threads in (2, 3) if case == "step" else (2,):
        r = _encode(cloth, backend, threads, CASES[case])
        assert r.data == ref.data, "%d threads: %d bytes, 1 thread: %d" % (threads, len(r.data), len(ref.data))
        assert np.array_equal(r.reconstruction.view(np.uint32), ref.reconstruction.view(np.uint32))
        for key in ("step", "rate_iterations", "kg", "sted", "bytes_pframes", "bytes_iframes"):
            assert r.stats.get(key) == ref.stats.get(key), key


def test_the_default_backend_encodes_the_c_backends_bytes(cloth):
    # the encoder's post-filter estimates run on the C table and the context's threads whatever
    # the context's own table: with OpenCL (where a device is present) the same stream
    for case in sorted(CASES):
        cpu = _encode(cloth, "cpu", 2, CASES[case])
        auto = _encode(cloth, "auto", 2, CASES[case])
        assert auto.data == cpu.data, (case, len(auto.data), len(cpu.data))


def test_threads_argument_of_encode_and_the_command_line(cloth, tmp_path):
    faces, frames = cloth
    one = sac.encode(faces, frames, step=0.04, threads=1, backend="cpu")
    assert sac.encode(faces, frames, step=0.04, threads=2, backend="cpu") == one
    with sac.Context("cpu", threads=1) as ctx, pytest.raises(ValueError, match="threads belong to the context"):
        sac.encode(faces, frames, context=ctx, threads=2)
    import subprocess
    import sys
    src, out = tmp_path / "in.npz", tmp_path / "out.sac"
    sac.save(src, faces, frames)
    run = subprocess.run([sys.executable, "-m", "sac", "-q", "encode", str(src), str(out), "--step", "0.04", "--threads", "2",
                          "--backend", "cpu"], capture_output=True, text=True)
    assert run.returncode == 0, run.stderr
    assert out.read_bytes() == one
