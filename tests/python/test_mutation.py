"""The quick version of fuzz/mutate.py: ~300 random flips, truncations, insertions,
deletions and overwritten runs of small real streams (both modes), each decoded in a
separate worker process; the worker must never die or hang, every case must end with a
clean stream error or a decode, frames before the damage must be intact, and damage behind
intact checksums must be caught. The full run (10,000+ cases, the bundled sample too) is
`python3 fuzz/mutate.py`."""
import importlib.util
import pathlib

MUTATE = pathlib.Path(__file__).resolve().parents[2] / "fuzz" / "mutate.py"


def _module():
    spec = importlib.util.spec_from_file_location("sac_fuzz_mutate", MUTATE)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_mutated_streams_never_crash_the_decoder():
    summary = _module().run(cases=320, seed=20240611, quick=True)
    assert summary["cases"] >= 300
    assert not summary["failures"], "\n".join(summary["failures"][:10])
    assert len(summary["kinds"]) == 7  # every kind of mutation ran
    # most cases end in an error, and the checksums catch most of those
    assert summary["outcomes"].get("SAC_ERROR_CHECKSUM_MISMATCH", 0) > 30


def test_mutated_streams_decode_alike_on_the_device():
    """The same mutations with the predictive decoder's pass 2 on the OpenCL device: every
    case must end as it does on the C path (the same error, or every frame's bits), and a
    predictive stream the decoder opens must decode on the device."""
    import pytest
    import sac
    devices = [b for b in sac.backends() if b.startswith("opencl:")]
    with sac.Context(backend=devices[0]) if devices else sac.Context(backend="cpu") as ctx:
        if not devices or "cl_khr_fp64" in ctx.backend:
            pytest.skip("no OpenCL device with cl_khr_fp64")
    summary = _module().run(cases=160, seed=20261224, quick=True, device=devices[0])
    assert summary["cases"] >= 150
    assert not summary["failures"], "\n".join(summary["failures"][:10])
    assert summary["outcomes"].get("ok", 0) + summary["outcomes"].get("SAC_ERROR_CHECKSUM_MISMATCH", 0) > 20
