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
                "flipped", "degenerate", "step", "rate_iterations", "kg", "sted")
_INFO_FIELDS = ("version_major", "version_minor", "nverts", "ntris", "nframes", "ncomponents", "bases",
                "bases_requested", "bits", "frame0_bits", "iframe_period", "bytes_header", "bytes_mesh",
                "bytes_basis", "bytes_pframes", "bytes_iframes", "bytes_total", "grid_step", "gop", "intra_shift",
                "residual_coder", "connectivity", "mixed_refs", "component_links", "coding_order", "near_weight", "distance_weight",
                "temporal_filter", "vertex_steps")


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


def _options(bases, bits, frame0_bits, iframe_period, polar, entropy_coding, mode, step=0.0, target_kg=0.0,
             target_sted=0.0, target_bpvf=0.0, gop=0, fits=0, drift_max=0.0, mixed_refs=8,
             component_links=True, temporal_filter=True, vertex_steps=None):
    opts = ffi.new("sac_encode_options *")
    lib.sac_encode_options_init(opts)
    if mode not in _MODES:
        raise ValueError("mode must be one of %s, got %r" % (sorted(_MODES), mode))
    for name, value in (("bases", bases), ("bits", bits), ("frame0_bits", frame0_bits),
                        ("iframe_period", iframe_period), ("gop", gop), ("fits", fits)):
        if not isinstance(value, (int, np.integer)) or isinstance(value, bool) or value < 0:
            raise ValueError("%s must be a non-negative int, got %r" % (name, value))
    opts.mode = _MODES[mode]
    opts.bases = int(bases)
    opts.bits = int(bits)
    opts.frame0_bits = int(frame0_bits)
    opts.iframe_period = int(iframe_period)
    opts.gop = int(gop)
    opts.fits = int(fits)
    if not isinstance(mixed_refs, (int, np.integer)) or isinstance(mixed_refs, bool) or not 0 <= mixed_refs <= 16:
        raise ValueError("mixed_refs must be an int in 0..16, got %r" % (mixed_refs,))
    opts.mixed_refs = int(mixed_refs) if mixed_refs else -1  # C: 0 is the default, -1 none
    if not isinstance(component_links, (bool, np.bool_)):
        raise ValueError("component_links must be True or False, got %r" % (component_links,))
    opts.component_links = 0 if component_links else -1  # C: 0 is the default (linked), -1 not
    if not isinstance(temporal_filter, (bool, np.bool_)):
        raise ValueError("temporal_filter must be True or False, got %r" % (temporal_filter,))
    opts.temporal_filter = 0 if temporal_filter else -1  # C: 0 is the default (on), -1 off
    if vertex_steps is not None and not isinstance(vertex_steps, (bool, np.bool_)):
        raise ValueError("vertex_steps must be None (the encoder's choice), True or False, got %r" % (vertex_steps,))
    opts.vertex_steps = 0 if vertex_steps is None else 1 if vertex_steps else -1  # C: 0 the encoder's choice
    opts.polar = 1 if polar else 0
    opts.entropy_coding = 1 if entropy_coding else 0
    for name, value in (("step", step), ("target_kg", target_kg), ("target_sted", target_sted),
                        ("target_bpvf", target_bpvf), ("drift_max", drift_max)):
        if value is None:
            value = 0.0
        if not isinstance(value, (int, float, np.floating, np.integer)) or isinstance(value, bool) or value < 0:
            raise ValueError("%s must be a non-negative number, got %r" % (name, value))
        setattr(opts, name, float(value))
    return opts


def encode_with_details(faces, frames, *, mode="predictive", bases=100, bits=18, frame0_bits=16, iframe_period=0,
                        polar=True, entropy_coding=True, step=0.0, target_kg=None, target_sted=None,
                        target_bpvf=None, gop=0, fits=0, reorder=False, drift_max=None, mixed_refs=8, component_links=True,
                        temporal_filter=True, vertex_steps=None, progress=None,
                        context=None, backend="auto"):
    """Like encode(), and also returns what a decoder will output and the encoder's statistics.

    Returns EncodeResult(data: bytes, reconstruction: (t, n, 3) float32, stats: dict). With
    reorder=True, reconstruction is in the decoder's vertex order and stats["vertex_map"]
    ((n,) uint32) gives the new index of each input vertex; with reorder="faces" the vertex
    order is the input's (no map).
    """
    frames = _frames_array(frames)
    f = faces_array(faces, frames.shape[1])
    opts = _options(bases, bits, frame0_bits, iframe_period, polar, entropy_coding, mode, step, target_kg,
                    target_sted, target_bpvf, gop, fits, drift_max, mixed_refs, component_links,
                    temporal_filter, vertex_steps)
    keep = []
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
            progress(int(done), int(total))
            return 0
        opts.progress = _cb
        keep.append(_cb)
    ctx = as_context(context, backend)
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
    return EncodeResult(data, recon, info)


def encode(faces, frames, *, bases=100, bits=18, **options):
    """Compresses an animation: faces (m, 3) ints, frames (t, n, 3) -> bytes.

    mode="predictive" (the default): every frame on one grid, each vertex predicted from its
    decoded neighbourhood; step (grid step in mean edge lengths, default 0.02), or target_kg
    (percent) and/or target_sted (both: the largest step that meets both), or target_bpvf alone
    sets the quality; gop (0: the encoder chooses 8 or
    16 by the step) frames per group:
    the frames between every gop-th one are B-frames, predicted from both sides (1: P-frames
    only, the structure of format 1.0); fits (0: all 4) local fits tried per frame, the
    smallest kept (1: the rigid fit alone, about 4 times faster to encode); drift_max (3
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
    and keeps the smaller stream, and is uniform otherwise (False: always uniform).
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
    return encode_with_details(faces, frames, bases=bases, bits=bits, **options).data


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
    context's; None: one per core), not with context=."""

    def __init__(self, data, *, context=None, backend="auto", threads=None):
        self._ctx = as_context(context, backend, threads)
        buf = _data_buffer(data)
        out = ffi.new("sac_decoder **")
        check(lib.sac_decoder_create(self._ctx.ptr, buf, len(buf), out), self._ctx.ptr)
        self._ptr = ffi.gc(out[0], lib.sac_decoder_destroy)
        self.info = info(data)
        self.nverts = self.info["nverts"]
        self.nframes = self.info["nframes"]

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


def decode(data, *, context=None, backend="auto", progress=None, threads=None):
    """Decompresses a stream: bytes -> (faces (m, 3) int32, frames (t, n, 3) float32).

    progress: callable(done, total) called after each frame, or True for a tqdm bar.
    threads: as sac.Context's (None: one per core); not with context=."""
    dec = Decoder(data, context=context, backend=backend, threads=threads)
    frames = np.empty((dec.nframes, dec.nverts, 3), dtype=np.float32)
    progress = _progress.make(progress, "decode")   # callable(done, total), or True for a bar
    for i in range(dec.nframes):
        dec.next_frame(frames[i])
        if progress is not None:
            progress(i + 1, dec.nframes)
    faces = dec.faces
    dec.close()
    return faces, frames
