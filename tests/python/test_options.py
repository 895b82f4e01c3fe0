"""sac_encode_options mean one thing (issue 25): C and Python defaults are one encoder, an option
the chosen mode would ignore is an error naming it, a progress callback cancels, and the paper
mode reports (and can stop) a closed loop that diverges."""
import warnings

import numpy as np
import pytest

import sac
from sac._native import ffi, lib

from conftest import make_animation


def bending_sheet(g, t):
    return make_animation(nx=g, ny=g, t=t)


def c_default_encode(faces, frames, mode):
    """sac_encode called from C's side of the binding with sac_encode_options_init's options
    (only the mode set), no Python option handling in between."""
    faces = np.ascontiguousarray(faces, dtype=np.uint32)
    frames = np.ascontiguousarray(frames, dtype=np.float32)
    opts = ffi.new("sac_encode_options *")
    lib.sac_encode_options_init_sized(opts, ffi.sizeof("sac_encode_options"))
    opts.mode = mode
    copts = ffi.new("sac_context_options *")
    lib.sac_context_options_init_sized(copts, ffi.sizeof("sac_context_options"))
    copts.backend = backend = ffi.new("char[]", b"cpu")
    ctx = ffi.new("sac_context **")
    assert lib.sac_context_create(copts, ctx) == lib.SAC_OK
    out, size = ffi.new("void **"), ffi.new("size_t *")
    try:
        err = lib.sac_encode(ctx[0], opts, frames.shape[1], len(faces), frames.shape[0],
                             ffi.from_buffer("uint32_t[]", faces), ffi.from_buffer("float[]", frames), out, size,
                             ffi.NULL, ffi.NULL)
        assert err == lib.SAC_OK, ffi.string(lib.sac_error_name(err))
        data = bytes(ffi.buffer(out[0], size[0]))
        lib.sac_free(ctx[0], out[0])
    finally:
        lib.sac_context_destroy(ctx[0])
    del backend
    return data


@pytest.mark.parametrize("mode", ["predictive", "paper"])
def test_c_and_python_defaults_give_the_same_bytes(mode):
    faces, frames = bending_sheet(11, 12)  # 121 vertices: the paper mode's 100 bases fit
    c_mode = lib.SAC_MODE_PREDICTIVE if mode == "predictive" else lib.SAC_MODE_PAPER
    kw = {} if mode == "predictive" else {"mode": "paper"}
    assert sac.encode(faces, frames, backend="cpu", **kw) == c_default_encode(faces, frames, c_mode)


def test_the_c_defaults_are_the_documented_ones():
    o = ffi.new("sac_encode_options *")
    lib.sac_encode_options_init_sized(o, ffi.sizeof("sac_encode_options"))
    assert o.mode == lib.SAC_MODE_PREDICTIVE
    assert (o.gop, o.fits, o.mixed_refs, o.component_links, o.temporal_filter) == (0, 4, 8, 1, 1)
    assert o.vertex_steps == -1 and o.drift_max == -1  # SAC_AUTO: the encoder chooses
    assert (o.bases, o.bits, o.frame0_bits, o.polar, o.entropy_coding) == (100, 18, 16, 1, 1)
    assert o.error_bound == 10.0 and o.error_iframes == 0 and o.tuning == ffi.NULL


@pytest.mark.parametrize("mode, option, value", [
    ("predictive", "bases", 10), ("predictive", "bits", 12), ("predictive", "polar", False),
    ("predictive", "error_iframes", True),
    ("paper", "step", 0.05), ("paper", "target_sted", 0.02), ("paper", "mixed_refs", 2),
    ("paper", "temporal_filter", False), ("paper", "gop", 4),
])
def test_an_option_the_mode_ignores_is_an_error_naming_it(mode, option, value):
    faces, frames = bending_sheet(6, 3)
    with pytest.raises(sac.InvalidArgumentError, match=option):
        sac.encode(faces, frames, mode=mode, backend="cpu", **{option: value})


def test_an_unknown_option_is_an_error():
    faces, frames = bending_sheet(6, 3)
    with pytest.raises(TypeError, match="bogus"):
        sac.encode(faces, frames, bogus=1)


@pytest.mark.parametrize("mode", ["predictive", "paper"])
def test_a_progress_callback_that_returns_true_cancels(mode):
    faces, frames = bending_sheet(11, 10)
    calls = []

    def stop(done, total):
        calls.append(done)
        return done >= 3

    with pytest.raises(sac.CancelledError, match="cancelled"):
        sac.encode(faces, frames, mode=mode, progress=stop, backend="cpu")
    assert calls[-1] == 3
    # a callback that returns None (most do) does not cancel
    sac.encode(faces, frames, mode=mode, progress=lambda d, t: None, backend="cpu")


def test_the_tuning_constants_change_the_encoder_only():
    faces, frames = bending_sheet(9, 10)
    plain = sac.encode_with_details(faces, frames, step=0.05, backend="cpu")
    tuned = sac.encode_with_details(faces, frames, step=0.05, tuning={"dead_zone": 1.2}, backend="cpu")
    assert plain.data != tuned.data
    for r in (plain, tuned):  # both are ordinary streams any decoder reads
        _, dec = sac.decode(r.data, backend="cpu")
        assert np.array_equal(dec, r.reconstruction)
    assert sac.encode(faces, frames, step=0.05, tuning={}, backend="cpu") == plain.data
    with pytest.raises(ValueError, match="no constant"):
        sac.encode(faces, frames, tuning={"not_a_constant": 1})


def test_a_diverging_paper_encode_warns_and_iframes_keep_it_within_the_bound():
    """The bundled cloth's closed loop diverges in the paper mode from frame 30 on (its frames'
    KG error grows to about 35 %). The encoder says so past the default bound of 10 %, and with
    error_iframes every frame stays within it."""
    from sac.cli import SAMPLE
    faces, frames = sac.load(SAMPLE)
    bound = 10.0
    with pytest.warns(sac.DivergenceWarning, match="diverged"):
        loose = sac.encode_with_details(faces, frames, mode="paper", backend="cpu")
    assert loose.stats["worst_frame_error"] > bound and loose.stats["frames_over_bound"] > 0
    assert loose.stats["iframes_added"] == 0
    with warnings.catch_warnings():
        warnings.simplefilter("error", sac.DivergenceWarning)
        fixed = sac.encode_with_details(faces, frames, mode="paper", error_bound=bound, error_iframes=True,
                                        backend="cpu")
    assert fixed.stats["iframes_added"] > 0 and fixed.stats["frames_over_bound"] == 0
    per_frame = [sac.kg_error(frames[i:i + 1], fixed.reconstruction[i:i + 1]) for i in range(len(frames))]
    assert max(per_frame) <= bound * 1.0001
    assert fixed.stats["worst_frame_error"] == pytest.approx(max(per_frame), rel=1e-3)
    _, dec = sac.decode(fixed.data, backend="cpu")  # the inserted I-frames decode, and seek
    assert np.array_equal(dec, fixed.reconstruction)
    d = sac.Decoder(fixed.data, backend="cpu")
    d.seek(17)
    assert np.array_equal(d.next_frame(), fixed.reconstruction[17])
