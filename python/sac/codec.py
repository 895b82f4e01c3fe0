"""Encode and decode mesh animations (numpy in, numpy out)."""
import collections

import numpy as np

from ._native import check, error_name, ffi, lib
from . import errors
from . import progress as _progress
from .context import as_context, faces_array

_MODES = {"paper": lib.SAC_MODE_PAPER, "predictive": lib.SAC_MODE_PREDICTIVE}

EncodeResult = collections.namedtuple("EncodeResult", "data reconstruction stats")

_STAT_FIELDS = ("t_frame0", "t_basis", "t_gradient", "t_polar", "t_project", "t_code", "t_restore", "t_solve",
                "bytes_header", "bytes_mesh", "bytes_basis", "bytes_pframes", "bytes_iframes", "bases",
                "flipped", "degenerate", "step", "rate_iterations", "kg", "sted", "bytes_grid",
                "worst_frame_error", "worst_frame", "frames_over_bound", "iframes_added")
_INFO_FIELDS = ("version_major", "version_minor", "nverts", "ntris", "nframes", "ncomponents", "bases",
                "bases_requested", "bits", "frame0_bits", "iframe_period", "bytes_header", "bytes_mesh",
                "bytes_basis", "bytes_pframes", "bytes_iframes", "bytes_total", "grid_step", "gop", "intra_shift",
                "residual_coder", "connectivity", "mixed_refs", "component_links", "coding_order", "near_weight", "distance_weight",
                "temporal_filter", "vertex_steps", "bytes_grid")


def _frames_array(frames):
    if isinstance(frames, (list, tuple)) and frames and all(hasattr(fr, "shape") for fr in frames):
        # a sequence of per-frame (n, 3) arrays: every frame must have frame 0's vertex count
        for i, fr in enumerate(frames):
            if np.shape(fr) != np.shape(frames[0]):
                raise ValueError("frames: frame %d has shape %s but frame 0 has %s (every frame must have the "
                                 "same vertices)" % (i, np.shape(fr), np.shape(frames[0])))
    arr = np.asarray(frames)
    if arr.ndim == 2:
        arr = arr[None]
    if arr.ndim != 3 or arr.shape[2] != 3:
        raise ValueError("frames must have shape (t, n, 3), got %s" % (np.shape(frames),))
    if not np.issubdtype(arr.dtype, np.floating) and not np.issubdtype(arr.dtype, np.integer):
        raise TypeError("frames must hold numbers, got %s" % arr.dtype)
    with np.errstate(over="ignore", invalid="ignore"):
        out = np.ascontiguousarray(arr, dtype=np.float32)
    bad = ~np.isfinite(out)
    if bad.any() and np.isfinite(arr[bad]).any():  # NaN and inf are left to the C check, which names them
        t, i = np.argwhere(bad & np.isfinite(arr))[0][:2]
        raise ValueError("frames: frame %d, vertex %d: a coordinate is beyond the float32 range" % (t, i))
    return out


#: Python option -> (mode it belongs to or None for both, kind). Unset (None) options keep the C
#: library's defaults (sac_encode_options_init): the Python and C encoders are one encoder.
_OPTIONS = {
    "iframe_period": (None, "count"),
    "step": ("predictive", "number"), "target_kg": ("predictive", "number"), "target_sted": ("predictive", "number"),
    "target_bpvf": ("predictive", "number"), "gop": ("predictive", "count"), "fits": ("predictive", "count"),
    "drift_max": ("predictive", "number"), "mixed_refs": ("predictive", "count"),
    "component_links": ("predictive", "bool"), "temporal_filter": ("predictive", "bool"),
    "vertex_steps": ("predictive", "auto_bool"), "decode_speed": ("predictive", "count"),
    "bases": ("paper", "count"), "bits": ("paper", "count"), "frame0_bits": ("paper", "count"),
    "polar": ("paper", "bool"), "entropy_coding": ("paper", "bool"),
    "error_bound": ("paper", "number"), "error_iframes": ("paper", "bool"),
}


def _options(mode, values, tuning=None, keep=None):
    """sac_encode_options from the library's defaults and the options the caller set (values:
    name -> value, None meaning unset). The C library refuses an option of the other mode."""
    opts = ffi.new("sac_encode_options *")
    lib.sac_encode_options_init_sized(opts, ffi.sizeof("sac_encode_options"))
    if mode not in _MODES:
        raise ValueError("mode must be one of %s, got %r" % (sorted(_MODES), mode))
    opts.mode = _MODES[mode]
    for name, value in values.items():
        if value is None:
            continue
        _mode, kind = _OPTIONS[name]
        if kind == "count":
            if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 0:
                raise ValueError("%s must be a non-negative int, got %r" % (name, value))
            value = int(value)
        elif kind in ("bool", "auto_bool"):
            if not isinstance(value, (bool, np.bool_)):
                raise ValueError("%s must be True or False%s, got %r" % (
                    name, " (or None: the encoder's choice)" if kind == "auto_bool" else "", value))
            value = 1 if value else 0
        else:
            if not isinstance(value, (int, float, np.floating, np.integer)) or isinstance(value, bool) or not value >= 0:
                raise ValueError("%s must be a non-negative number, got %r" % (name, value))
            value = float(value)
        if name == "mixed_refs" and value > 16:
            raise ValueError("mixed_refs must be an int in 0..16, got %r" % (value,))
        if name == "decode_speed" and value > 4:
            raise ValueError("decode_speed must be an int in 0..4, got %r" % (value,))
        setattr(opts, name, value)
    if tuning:
        t = ffi.new("sac_tuning *")
        lib.sac_tuning_init(t)
        for name, value in tuning.items():
            if not hasattr(t, name) or name == "struct_size":
                raise ValueError("tuning: no constant %r" % (name,))
            setattr(t, name, value)
        opts.tuning = t
        if keep is not None:
            keep.append(t)
    return opts


def encode_with_details(faces, frames, *, mode="predictive", reorder=False, progress=None, context=None,
                        backend="auto", tuning=None, threads=None, **options):
    """Like encode(), and also returns what a decoder will output and the encoder's statistics.

    Returns EncodeResult(data: bytes, reconstruction: (t, n, 3) float32, stats: dict). With
    reorder=True, reconstruction is in the decoder's vertex order and stats["vertex_map"]
    ((n,) uint32) gives the new index of each input vertex; with reorder="faces" the vertex
    order is the input's (no map). In the paper mode a stats["worst_frame_error"] above
    error_bound (default 10, KG % of one frame) also raises a sac.DivergenceWarning.
    """
    unknown = sorted(set(options) - set(_OPTIONS))
    if unknown:
        raise TypeError("unknown encode option%s: %s" % ("s" if len(unknown) > 1 else "", ", ".join(unknown)))
    frames = _frames_array(frames)
    f = faces_array(faces, frames.shape[1])
    keep = []
    opts = _options(mode, options, tuning, keep)
    vertex_map = None
    if reorder not in (False, True, "faces"):
        raise ValueError("reorder must be False, True or \"faces\", not %r" % (reorder,))
    if reorder == "faces":
        opts.reorder = 2
    elif reorder:
        vertex_map = np.empty(frames.shape[1], dtype=np.uint32)
        buf = ffi.from_buffer("uint32_t[]", vertex_map, require_writable=True)
        opts.reorder = 1
        opts.vertex_map = buf
        keep.append(buf)
    progress = _progress.make(progress, "encode")   # True: a tqdm bar (or a stderr line)
    if progress is not None:

        @ffi.callback("int(void *, size_t, size_t)")
        def _cb(user, done, total):
            # a callable that returns True cancels the encode (sac.CancelledError)
            return 1 if progress(int(done), int(total)) is True else 0
        opts.progress = _cb
        keep.append(_cb)
    ctx = as_context(context, backend, threads)
    recon = np.empty_like(frames)
    stats = ffi.new("sac_encode_stats *")
    stats.struct_size = ffi.sizeof("sac_encode_stats")
    out = ffi.new("void **")
    size = ffi.new("size_t *")
    check(lib.sac_encode(ctx.ptr, opts, frames.shape[1], len(f), frames.shape[0],
                         ffi.from_buffer("uint32_t[]", f), ffi.from_buffer("float[]", frames), out, size,
                         ffi.from_buffer("float[]", recon, require_writable=True), stats), ctx.ptr)
    try:
        data = bytes(ffi.buffer(out[0], size[0]))
    finally:
        lib.sac_free(ctx.ptr, out[0])
    info = {k: getattr(stats, k) for k in _STAT_FIELDS}
    if vertex_map is not None:
        info["vertex_map"] = vertex_map
    if mode == "paper":
        bound = opts.error_bound  # the library's default unless the caller set one
        if info["worst_frame_error"] > bound:
            import warnings
            warnings.warn(errors.DivergenceWarning(
                "the paper mode's closed loop diverged: frame %d has a KG error of %.3g %% (error_bound %g); "
                "%d frames past the bound%s" % (info["worst_frame"], info["worst_frame_error"], bound,
                                                info["frames_over_bound"],
                                                "" if options.get("error_iframes") else
                                                " (error_iframes=True codes such frames as I-frames)")),
                stacklevel=3)
    return EncodeResult(data, recon, info)


def encode(faces, frames, **options):
    """Compresses an animation: faces (m, 3) ints, frames (t, n, 3) -> bytes.

    mode="predictive" (the default): every frame on one grid, each vertex predicted from its
    decoded neighbourhood; step (grid step in mean edge lengths, default 0.02), or target_kg
    (percent) and/or target_sted (both: the largest step that meets both), or target_bpvf alone
    sets the quality; gop (0: the encoder chooses 8 or
    16 by the step) frames per group:
    the frames between every gop-th one are B-frames, predicted from both sides (1: P-frames
    only, the structure of format 1.0); fits (0: all 4) local fits tried per frame and
    family (the rotation's and the identity's), the smallest kept (1: the rigid fit and the
    translation alone, about 4 times faster to encode); drift_max (3
    steps; with both error targets the encoder also tries no cap, then 1.5 where KG binds,
    keeping the smallest; float("inf"): no cap) how far the encoder may follow its decoded neighbours'
    shared error: a larger cap is cheaper at loose STED targets and lets KG grow; mixed_refs
    (8; 0..16, 0: none) how many past anchors a frame may mix into its prediction (format 1.6:
    the decoder fits each vertex's mix to its decoded neighbourhood; it holds that many past
    frames); component_links (True; format 1.7) predicts the first vertices of each connected
    component after the first from the surface of the earlier ones nearest it (False: the
    predictor of format 1.6); temporal_filter (True; format 1.8) has the decoder filter each
    frame toward its group's other frames, as far as the encoder says per frame (False: the
    output of format 1.7); vertex_steps (None: the encoder's choice; format 1.9) scales each
    vertex's step by its edge lengths in frame 0 (True), finer where the triangles are small,
    which STED rewards and KG does not; None tries it under a STED target where STED binds
    and keeps the smaller stream, and is uniform otherwise (False: always uniform);
    decode_speed (1; 0..4) trades bits for decode time: 0 caps nothing (the fewest bits), 1
    caps the mixed references at 4 and the post-filter at one pass, 2 at 2 and one, 3 uses
    neither, 4 neither and no rotation (only the fits toward the identity, and ring weights
    that do not fall with distance; bench/README.md has the curve). At every level the fits
    toward the identity (no rotation) are chosen where they serve: a predictive stream is
    format 2.1, which libsac 1.2 and later decode.
    Both modes: reorder (False) lets the encoder renumber the vertices and reorder the faces
    into a traversal order whose connectivity costs far fewer bits; decode() then returns
    that order (encode_with_details gives the map). reorder="faces" (predictive mode): the
    vertex order is kept and only the faces come back in the coder's order, for 4 to 9 bits
    per vertex more than reorder=True and far fewer than the triangle list in the input's
    order.
    mode="paper": the method of the paper, faithfully: bases (l, 100), bits (18), frame0_bits
    (16), polar (True), entropy_coding (True).
    Both: iframe_period (0: frame 0 only), progress (callable(done, total), or True for a
    tqdm bar on a terminal), context / backend.
    """
    return encode_with_details(faces, frames, **options).data


def _data_buffer(data):
    if isinstance(data, str):
        raise TypeError("data must be bytes-like (a .sac stream), not str")
    return ffi.from_buffer(data)


def info(data):
    """The stream's header and section sizes as a dict (nothing is decoded)."""
    buf = _data_buffer(data)
    out = ffi.new("sac_stream_info *")
    out.struct_size = ffi.sizeof("sac_stream_info")
    msg = ffi.new("char[]", 1024)
    code = lib.sac_stream_info_get(buf, len(buf), out, msg, 1024)
    if code != lib.SAC_OK:
        raise errors.from_code(int(code), error_name(code), ffi.string(msg).decode(errors="replace"))
    d = {k: getattr(out, k) for k in _INFO_FIELDS}
    d["mode"] = {v: k for k, v in _MODES.items()}.get(out.mode, int(out.mode))
    d["polar"] = bool(out.polar)
    d["entropy_coding"] = bool(out.entropy_coding)
    d["order_free"] = out.order_free == 1        # vertices and faces in the coder's order
    d["face_order_free"] = out.order_free in (1, 2)  # 2: the vertex order is the input's
    n_t = d["nverts"] * d["nframes"]
    d["bpvf"] = 8.0 * d["bytes_total"] / n_t
    pf = d["nverts"] * max(d["nframes"] - 1, 1)
    d["bpvf_pframes"] = 8.0 * d["bytes_pframes"] / pf
    return d


class Decoder:
    """Frame-at-a-time decoding: iterate for (n, 3) float32 frames; seek(i) for random access;
    decode_range(first, count) for several frames at once. threads: as sac.Context's (a new
    context's; None: one per core), not with context=. postfilter (True): the stream's output
    post-filter; False returns the frames as decoded, faster and rougher (settable at any
    time: the filter is never a reference, so nothing drifts)."""

    def __init__(self, data, *, context=None, backend="auto", threads=None, postfilter=True):
        self._ctx = as_context(context, backend, threads)
        buf = _data_buffer(data)
        out = ffi.new("sac_decoder **")
        check(lib.sac_decoder_create(self._ctx.ptr, buf, len(buf), out), self._ctx.ptr)
        self._ptr = ffi.gc(out[0], lib.sac_decoder_destroy)
        self.info = info(data)
        self.nverts = self.info["nverts"]
        self.nframes = self.info["nframes"]
        self.postfilter = postfilter

    @property
    def postfilter(self):
        """Whether the frames returned go through the stream's post-filter (True by default;
        no effect where the stream has none)."""
        return self._postfilter

    @postfilter.setter
    def postfilter(self, on):
        if not isinstance(on, (bool, np.bool_)):
            raise TypeError("postfilter must be True or False, got %r" % (on,))
        self._check(lib.sac_decoder_set_postfilter(self._ptr, 1 if on else 0))
        self._postfilter = bool(on)

    def _check(self, code):
        if code != lib.SAC_OK:
            n = lib.sac_decoder_last_error(self._ptr, ffi.NULL, 0)
            buf = ffi.new("char[]", n + 1)
            lib.sac_decoder_last_error(self._ptr, buf, n + 1)
            raise errors.from_code(int(code), error_name(code), ffi.string(buf).decode(errors="replace"))

    @property
    def faces(self):
        """The connectivity, int32 (m, 3)."""
        f = np.empty((self.info["ntris"], 3), dtype=np.uint32)
        self._check(lib.sac_decoder_faces(self._ptr, ffi.from_buffer("uint32_t[]", f, require_writable=True), f.size))
        return f.astype(np.int32)

    @property
    def backend(self):
        """Where the per-vertex predictions run: "opencl:<device>", or "cpu" (with the reason
        in parentheses where a device refused or failed; the frames are the same bits)."""
        return ffi.string(lib.sac_decoder_backend(self._ptr)).decode(errors="replace")

    @property
    def position(self):
        """The index of the frame the next next_frame() call returns."""
        return int(lib.sac_decoder_position(self._ptr))

    def seek(self, frame):
        """Makes `frame` the next one returned (decoding restarts at the I-frame at or before it)."""
        self._check(lib.sac_decoder_seek(self._ptr, int(frame)))

    def next_frame(self, out=None):
        """Decodes the next frame into `out` (a C-contiguous float32 (n, 3) array; a new one if
        None) and returns it. EndOfStreamError after the last frame."""
        if out is None:
            out = np.empty((self.nverts, 3), dtype=np.float32)
        elif out.dtype != np.float32 or out.shape != (self.nverts, 3) or not out.flags.c_contiguous:
            raise ValueError("out must be a C-contiguous float32 array of shape (%d, 3)" % self.nverts)
        self._check(lib.sac_decoder_next_frame(self._ptr, ffi.from_buffer("float[]", out, require_writable=True),
                                               out.size))
        return out

    def decode_range(self, first, count, out=None):
        """Decodes frames first .. first + count - 1 into `out` (a C-contiguous float32
        (count, n, 3) array; a new one if None) on the context's threads and returns it; the
        next next_frame() then returns frame first + count. ValueError for frames past the
        last or a wrong `out`."""
        first, count = int(first), int(count)
        if count < 1 or first < 0 or first + count > self.nframes:
            raise ValueError("frames %d .. %d are not all among the %d frames" % (first, first + count - 1, self.nframes))
        if out is None:
            out = np.empty((count, self.nverts, 3), dtype=np.float32)
        elif out.dtype != np.float32 or out.shape != (count, self.nverts, 3) or not out.flags.c_contiguous:
            raise ValueError("out must be a C-contiguous float32 array of shape (%d, %d, 3)" % (count, self.nverts))
        self._check(lib.sac_decoder_decode_range(self._ptr, first, count,
                                                 ffi.from_buffer("float[]", out, require_writable=True), out.size))
        return out

    def __iter__(self):
        while self.position < self.nframes:
            yield self.next_frame()

    def close(self):
        """Releases the decoder now (otherwise when garbage-collected)."""
        if self._ptr is not None:
            ffi.release(self._ptr)
            self._ptr = None


def decode(data, *, context=None, backend="auto", progress=None, threads=None, postfilter=True):
    """Decompresses a stream: bytes -> (faces (m, 3) int32, frames (t, n, 3) float32).

    progress: callable(done, total) called after each frame, or True for a tqdm bar.
    threads: as sac.Context's (None: one per core); not with context=. postfilter: as
    Decoder's (False: the frames as decoded, without the stream's output filter)."""
    dec = Decoder(data, context=context, backend=backend, threads=threads, postfilter=postfilter)
    frames = np.empty((dec.nframes, dec.nverts, 3), dtype=np.float32)
    progress = _progress.make(progress, "decode")   # callable(done, total), or True for a bar
    for i in range(dec.nframes):
        dec.next_frame(frames[i])
        if progress is not None:
            progress(i + 1, dec.nframes)
    faces = dec.faces
    dec.close()
    return faces, frames
