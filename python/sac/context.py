"""Contexts (a backend: the C path or an OpenCL device) and the per-frame stage functions."""
import numpy as np

from ._native import check, ffi, lib
from . import errors

_PRECISION = {"double": lib.SAC_PRECISION_DOUBLE, "float": lib.SAC_PRECISION_FLOAT}


def backends():
    """The available backends: 'cpu' first, then 'opencl:<platform: device>' per OpenCL device."""
    needed = ffi.new("size_t *")
    check(lib.sac_list_backends(ffi.NULL, 0, needed))
    buf = ffi.new("char[]", needed[0])
    check(lib.sac_list_backends(buf, needed[0], ffi.NULL))
    return [line for line in ffi.string(buf).decode().splitlines() if line]


class Context:
    """A libsac context on one backend: "cpu", "opencl", "auto" (default) or "opencl:<name>".

    threads: the threads its decoders and the predictive mode's encoder run on, the caller's
    included (0, the default: one per online core; 1: no thread started; at most 256). They
    start with the context and stop with it; every thread count decodes the same bits and
    encodes the same bytes.

    A context may be shared between threads. It is released when garbage-collected, or at
    once with close() / a with-block.
    """

    def __init__(self, backend="auto", *, threads=0):
        if not isinstance(backend, str):
            raise TypeError("backend must be a str, got %r" % type(backend).__name__)
        threads = _threads(threads)
        opts = ffi.new("sac_context_options *")
        lib.sac_context_options_init_sized(opts, ffi.sizeof("sac_context_options"))
        opts.threads = threads
        name = ffi.new("char[]", backend.encode())
        message = ffi.new("char[]", 4096)
        opts.backend = name
        opts.error_message = message
        opts.error_message_size = 4096
        out = ffi.new("sac_context **")
        code = lib.sac_context_create(opts, out)
        if code != lib.SAC_OK:
            raise errors.from_code(int(code), ffi.string(lib.sac_error_name(code)).decode(),
                                   ffi.string(message).decode(errors="replace"))
        self._ptr = ffi.gc(out[0], lib.sac_context_destroy)

    @property
    def ptr(self):
        """The cffi sac_context pointer (ValueError once closed)."""
        if self._ptr is None:
            raise ValueError("context is closed")
        return self._ptr

    @property
    def backend(self):
        """The backend the context runs on: "cpu" or "opencl:<device name>"."""
        return ffi.string(lib.sac_context_backend(self.ptr)).decode()

    def close(self):
        """Releases the context now (otherwise when garbage-collected)."""
        if self._ptr is not None:
            ffi.release(self._ptr)
            self._ptr = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __repr__(self):
        return "sac.Context(%r)" % (self.backend if self._ptr is not None else "closed")


def _threads(threads):
    """threads as an int in 0..2**32-1 (TypeError, ValueError)."""
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)):
        raise TypeError("threads must be an int, got %r" % type(threads).__name__)
    if not 0 <= int(threads) < 2 ** 32:
        raise ValueError("threads must be 0 (one per core) or a positive count, got %d" % threads)
    return int(threads)


def as_context(context=None, backend="auto", threads=None):
    """`context` if given (it must be a Context; threads must then be None: a context's threads
    are fixed when it is made), else a new Context(backend, threads=threads or 0)."""
    if context is not None:
        if not isinstance(context, Context):
            raise TypeError("context must be a sac.Context")
        if threads is not None:
            raise ValueError("threads belong to the context: pass threads= to sac.Context, not with context=")
        return context
    return Context(backend, threads=0 if threads is None else threads)


def _precision(precision):
    try:
        return _PRECISION[precision]
    except KeyError:
        raise ValueError("precision must be 'double' or 'float', got %r" % (precision,)) from None


def _array(name, value, shape_tail, dtype=np.float64):
    arr = np.ascontiguousarray(value, dtype=dtype)
    if arr.ndim != len(shape_tail) + 1 or tuple(arr.shape[1:]) != shape_tail:
        raise ValueError("%s must have shape (N, %s), got %s"
                         % (name, ", ".join(map(str, shape_tail)), arr.shape))
    return arr


def faces_array(faces, nverts=None, name="faces"):
    """faces as C-contiguous uint32 (m, 3) after checking the range."""
    f = np.asarray(faces)
    if f.ndim != 2 or f.shape[1] != 3:
        raise ValueError("%s must have shape (m, 3), got %s" % (name, f.shape))
    if not np.issubdtype(f.dtype, np.integer):
        raise TypeError("%s must hold integers, got %s" % (name, f.dtype))
    if f.size and (f.min() < 0 or (nverts is not None and f.max() >= nverts)):
        raise ValueError("%s holds indices outside [0, %s)" % (name, nverts))
    return np.ascontiguousarray(f, dtype=np.uint32)


def deformation_gradients(faces, src, dst, *, precision="double", context=None, backend="auto"):
    """Per-triangle deformation gradients (m, 3, 3) from the src to the dst positions (n, 3)."""
    src = _array("src", src, (3,))
    dst = _array("dst", dst, (3,))
    if src.shape != dst.shape:
        raise ValueError("src and dst must have the same shape, got %s and %s" % (src.shape, dst.shape))
    f = faces_array(faces, len(src))
    ctx = as_context(context, backend)
    out = np.empty((len(f), 3, 3))
    check(lib.sac_deformation_gradients(
        ctx.ptr, _precision(precision), len(src), len(f), ffi.from_buffer("uint32_t[]", f),
        ffi.from_buffer("double[]", src), ffi.from_buffer("double[]", dst),
        ffi.from_buffer("double[]", out, require_writable=True)), ctx.ptr)
    return out


def polar_decompose(J, *, precision="double", context=None, backend="auto"):
    """J = U P per matrix: returns (U, P), each (count, 3, 3); U in SO(3), P symmetric."""
    J = _array("J", J, (3, 3))
    ctx = as_context(context, backend)
    U = np.empty_like(J)
    P = np.empty_like(J)
    check(lib.sac_polar_decompose(ctx.ptr, _precision(precision), len(J), ffi.from_buffer("double[]", J),
                                  ffi.from_buffer("double[]", U, require_writable=True),
                                  ffi.from_buffer("double[]", P, require_writable=True)), ctx.ptr)
    return U, P


def rotation_log(U, *, precision="double", context=None, backend="auto"):
    """(a1, a2, a3) per rotation in the basis of the paper's eq 7: (count, 3)."""
    U = _array("U", U, (3, 3))
    ctx = as_context(context, backend)
    a = np.empty((len(U), 3))
    check(lib.sac_rotation_log(ctx.ptr, _precision(precision), len(U), ffi.from_buffer("double[]", U),
                               ffi.from_buffer("double[]", a, require_writable=True)), ctx.ptr)
    return a


def rotation_exp(a, *, precision="double", context=None, backend="auto"):
    """The rotations (count, 3, 3) whose logs are a (count, 3)."""
    a = _array("a", a, (3,))
    ctx = as_context(context, backend)
    U = np.empty((len(a), 3, 3))
    check(lib.sac_rotation_exp(ctx.ptr, _precision(precision), len(a), ffi.from_buffer("double[]", a),
                               ffi.from_buffer("double[]", U, require_writable=True)), ctx.ptr)
    return U
