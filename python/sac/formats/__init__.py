"""Animation formats of the tools people export from, read and written by ``sac.load`` and
``sac.save`` according to the file's extension (one module per format):

============================  ==============  ==========================================
extension                     module          what it holds
============================  ==============  ==========================================
``.pc2``                      ``pc2``         point cache (Blender, Maya, 3ds Max): positions only
``.mdd``                      ``mdd``         point cache (LightWave, Houdini, Blender), big-endian
``.glb``, ``.gltf``           ``gltf``        glTF 2.0: morph targets, skins and node animations
                                              baked (read); morph targets (written)
``.usd``, ``.usda``,          ``usd``         USD: a UsdGeomMesh with time-sampled points
``.usdc``
``.abc``                      ``alembic``     Alembic: a PolyMesh with animated positions (bpy)
============================  ==============  ==========================================

Point caches hold positions only: the faces come from a *rest mesh*, an .obj, .ply or .npz
(anything ``sac.load`` reads; its faces are used, its vertex count must match). Name it with
``rest=``::

    faces, frames = sac.load("anim.pc2", rest="rest.obj")
    sac.save("out.mdd", faces, frames, rest="out_rest.obj")   # writes both files

Without ``rest=``, ``load`` uses the file beside the cache with the same stem (``anim.obj``,
``anim.ply`` or ``anim.npz``: exactly one must exist) and ``save`` writes ``<stem>.obj`` beside
the cache; ``rest=False`` writes the cache alone. ``rest=`` may also be a faces array (m, 3)
when loading. The command line has ``--rest`` for the same (``sac encode anim.pc2 a.sac
--rest rest.obj``).

glTF and USD need ``pygltflib`` and ``usd-core`` (imported on first use; ``pip install
sac[formats]``). Alembic needs Blender as a Python module (bpy), which pins numpy < 2 and so
runs in a virtual environment of its own (``tools/setup_bpy.sh``; see ``alembic``). The
options of each format are keyword arguments of ``sac.load`` / ``sac.save``; see the
module's ``load`` and ``save``.
"""
import importlib
import os

__all__ = ["EXTENSIONS", "load", "save", "format_of"]

#: extension -> module name in this package
EXTENSIONS = {".pc2": "pc2", ".mdd": "mdd", ".glb": "gltf", ".gltf": "gltf", ".usd": "usd",
              ".usda": "usd", ".usdc": "usd", ".abc": "alembic"}


def format_of(path):
    """The format module's name for ``path`` (by extension, case-insensitive), or None."""
    return EXTENSIONS.get(os.path.splitext(os.fspath(path))[1].lower())


def _module(path):
    name = format_of(path)
    if name is None:
        raise ValueError("%s: not a format of sac.formats (extensions: %s)"
                         % (path, ", ".join(sorted(EXTENSIONS))))
    return importlib.import_module("." + name, __name__)


def load(path, **options):
    """Reads ``path`` with the module its extension names; returns ``(faces, frames)``
    (int32 (m, 3), float32 (t, n, 3)). ``options`` go to that module's ``load``."""
    return _module(path).load(os.fspath(path), **options)


def save(path, faces, frames, *, overwrite=False, **options):
    """Writes ``(faces, frames)`` to ``path`` with the module its extension names; returns the
    list of files written. ``options`` go to that module's ``save``."""
    return _module(path).save(os.fspath(path), faces, frames, overwrite=overwrite, **options)
