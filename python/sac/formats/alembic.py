"""Alembic (.abc): a PolyMesh with animated positions, read and written through Blender's own
Alembic importer and exporter (bpy, run in a process of its own: see ``sac.formats._bpy``).

bpy is an optional dependency that cannot share this environment (it pins numpy < 2):
``bash tools/setup_bpy.sh`` gives it a virtual environment (``build-bpy/venv``) that this
module finds by itself, or set ``SAC_BPY_PYTHON`` to a python with bpy. Without it ``load``
and ``save`` raise ImportError naming bpy.

Read: the archive's mesh object (the one named ``object=`` when there are several), sampled
at every frame of the archive's time range at ``fps`` frames per second (Blender maps
seconds to frames at the scene's rate; default 24, Blender's and ``save``'s), each frame in
world space (animated transforms included); polygons fan-triangulated. A mesh whose
topology changes between frames is refused, naming the first such frame.

Written: one PolyMesh object (``name=``, default "sac") whose positions are sampled at
frames 0 .. t-1 (time i / fps seconds), without normals or UVs.

Axes: the positions are the numbers stored in the file (``axes="file"``; Alembic is Y-up,
as Maya and Houdini are, and Blender's exporter turns its Z-up scene Y-up);
``axes="blender"`` gives or takes Blender's Z-up scene coordinates instead.
"""
import os

import numpy as np

from . import _bpy, _common
from .. import io as _io

_WHAT = "Alembic files"


def _check_axes(axes):
    if axes not in ("file", "blender"):
        raise ValueError("axes must be 'file' (Y-up, as stored) or 'blender' (Z-up), got %r" % (axes,))


def read(path, object=None, fps=24.0, axes="file"):   # noqa: A002  (the object's name)
    """Reads the animated mesh: a dict with ``faces``, ``frames``, ``object`` (its name),
    ``objects`` (every mesh object's name) and ``frame_start`` / ``frame_end`` (Blender's
    frame range of the archive)."""
    _check_axes(axes)
    if not fps > 0:
        raise ValueError("load: fps must be positive, got %r" % (fps,))
    if object is not None and not isinstance(object, str):
        raise ValueError("load: object= must be an object's name (str), got %r" % (object,))
    _bpy.require(_WHAT)
    path = os.path.abspath(path)
    if not os.path.isfile(path):
        raise FileNotFoundError(2, "no such file", path)
    result, arrays = _bpy.call(_WHAT, "abc_read", path=path, object=object, fps=float(fps), axes=axes)
    frames = arrays["frames"]
    faces = _io._finish_faces(arrays["faces"].astype(np.int64), frames.shape[1], "%s: %r" % (path, result["object"]), 0)
    if not np.isfinite(frames).all():
        raise ValueError("%s: %r has non-finite positions" % (path, result["object"]))
    result.update(faces=faces, frames=frames)
    return result


def load(path, object=None, fps=24.0, axes="file"):   # noqa: A002
    """Reads an Alembic cache's animated mesh; returns ``(faces, frames)``.

    ``object``: the mesh object's name, needed when the archive has several. ``fps``: the
    frame rate the archive is sampled at (default 24). ``axes``: "file" or "blender"."""
    d = read(path, object=object, fps=fps, axes=axes)
    return d["faces"], d["frames"]


def save(path, faces, frames, *, overwrite=False, fps=24.0, name="sac", axes="file"):
    """Writes an Alembic archive with one PolyMesh with animated positions; returns ``[path]``.

    ``fps``: frame i is at i / fps seconds. ``name``: the object's name. ``axes``: "file"
    (the positions as stored, Y-up) or "blender" (Blender's Z-up coordinates)."""
    _check_axes(axes)
    if not fps > 0:
        raise ValueError("save: fps must be positive, got %r" % (fps,))
    if not isinstance(name, str) or not name or "/" in name:
        raise ValueError("save: name must be a non-empty object name without '/', got %r" % (name,))
    faces, frames = _common.validate(faces, frames)
    _bpy.require(_WHAT)
    path = os.path.abspath(path)
    _common.check_target(path, overwrite)
    tmp = _common.temp_path_like(path)
    try:
        _bpy.call(_WHAT, "abc_write", arrays={"faces": faces, "frames": frames}, path=tmp,
                  fps=float(fps), name=name, axes=axes)
        if not os.path.isfile(tmp):
            raise RuntimeError("save: Blender's Alembic exporter wrote no file for %s" % path)
        _common.move_into_place(tmp, path, overwrite)
    finally:
        if os.path.lexists(tmp):
            os.remove(tmp)
    return [path]
