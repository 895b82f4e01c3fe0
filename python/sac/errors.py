"""Typed exceptions, one per sac_error code. Each carries .code, .name and .message.

They also derive from the matching builtin (ValueError, MemoryError, ...) so that
generic handlers keep working.
"""


class SacError(Exception):
    """A libsac error: .code (the C enum value), .name (e.g. 'SAC_ERROR_BAD_MESH'), .message."""

    def __init__(self, code, name, message):
        self.code = code
        self.name = name
        self.message = message
        super().__init__("%s: %s" % (name, message) if message else name)


class InvalidArgumentError(SacError, ValueError): pass
class OutOfMemoryError(SacError, MemoryError): pass
class BufferTooSmallError(SacError, ValueError): pass
class BadMeshError(SacError, ValueError): pass
class CorruptStreamError(SacError, ValueError): pass
class TruncatedStreamError(CorruptStreamError): pass
class ChecksumMismatchError(CorruptStreamError): pass
class UnsupportedVersionError(SacError, ValueError): pass
class BasisMismatchError(SacError, RuntimeError): pass
class NumericalError(SacError, ArithmeticError): pass
class NoDeviceError(SacError, LookupError): pass
class OpenCLError(SacError, RuntimeError): pass
class KernelBuildError(OpenCLError): pass
class UnsupportedError(SacError, NotImplementedError): pass
class EndOfStreamError(SacError, EOFError): pass
class InternalError(SacError, RuntimeError): pass
class CancelledError(SacError): pass


class DivergenceWarning(UserWarning):
    """The paper mode's closed loop diverged: a frame's error passed the encode's error_bound."""


_BY_CODE = {
    1: InvalidArgumentError, 2: OutOfMemoryError, 3: BufferTooSmallError, 4: BadMeshError,
    5: CorruptStreamError, 6: TruncatedStreamError, 7: ChecksumMismatchError,
    8: UnsupportedVersionError, 9: BasisMismatchError, 10: NumericalError, 11: NoDeviceError,
    12: OpenCLError, 13: KernelBuildError, 14: UnsupportedError, 15: EndOfStreamError,
    16: InternalError, 17: CancelledError,
}


def from_code(code, name, message):
    """The typed exception (a SacError subclass) for a sac_error code, name and message."""
    return _BY_CODE.get(code, SacError)(code, name, message)
