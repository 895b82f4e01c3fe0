"""libsac: Spectral Animation Compression for triangle-mesh animations.

    faces, frames = sac.load("clip.npz")          # (m,3) int32, (t,n,3) float32
    sac.kg_error(frames, decoded), sac.sted(faces, frames, decoded)
    data = sac.encode(faces, frames)               # bytes (mode="paper": the paper's method)
    faces, decoded = sac.decode(data)
    sac.backends()                                 # ['cpu', 'opencl:...']
    sac.load("anim.pc2", rest="rest.obj"); sac.save("anim.glb", faces, frames)   # sac.formats
    sac.pictures.render(...), sac.pictures.plot_rd(...), sac.batch.compress_folder(...)
"""
from ._native import ffi as _ffi, lib as _lib
from .errors import *  # noqa: F401,F403  (the typed exceptions)
from .context import Context, backends, deformation_gradients, polar_decompose, rotation_exp, rotation_log
from .metrics import kg_error, sted
from .io import load, save
from .codec import Decoder, EncodeResult, decode, encode, encode_with_details, info
from . import batch, formats, pictures, progress  # noqa: E402  (their heavy imports wait for first use)

__version__ = _ffi.string(_lib.sac_version_string()).decode()
