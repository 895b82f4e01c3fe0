"""The Blender add-on (``addon/``) and its packaging: ``python3 -m sac.blender OUT.zip`` writes a
zip that Blender installs as an add-on (Edit > Preferences > Add-ons > Install from Disk),
named ``sac_libsac``: the add-on, this ``sac`` package and the libsac it loads, in the
add-on's ``_vendor`` folder, and, when this interpreter is CPython 3.11 like Blender 4.2-4.5's,
its ``cffi`` and ``pycparser`` (Blender ships numpy but not cffi). The zip works on machines
like the one that built it: libsac's shared libraries (BLAS, CHOLMOD, ARPACK, OpenCL loader)
must be installed there too.

Nothing here imports bpy; the add-on itself is documented in ``addon/__init__.py``.
"""
import os
import pathlib
import sys
import zipfile

ADDON = "sac_libsac"
_HERE = pathlib.Path(__file__).resolve().parent


def _files(root, skip=("__pycache__",), suffixes=(".py", ".h", ".txt")):
    for p in sorted(root.rglob("*")):
        if p.is_file() and not any(part in skip for part in p.relative_to(root).parts) and p.suffix in suffixes:
            yield p


def build_zip(out, *, bundle_cffi=None, overwrite=False):
    """Writes the add-on zip to ``out``; returns a list of what went in (paths in the zip).

    ``bundle_cffi``: copy this interpreter's cffi and pycparser in (default: when it is
    CPython 3.11). FileExistsError if ``out`` exists and not ``overwrite``."""
    from .. import _native
    from ..io import _atomic_write
    out = os.fspath(out)
    if os.path.lexists(out) and not overwrite:
        raise FileExistsError("%s exists (pass overwrite=True, --force on the command line)" % out)
    if bundle_cffi is None:
        bundle_cffi = sys.implementation.name == "cpython" and sys.version_info[:2] == (3, 11)
    pkg = _HERE.parent
    entries = [(_HERE / "addon" / "__init__.py", ADDON + "/__init__.py")]
    for p in _files(pkg, skip=("__pycache__", "blender", "data")):
        entries.append((p, "%s/_vendor/sac/%s" % (ADDON, p.relative_to(pkg).as_posix())))
    lib = pathlib.Path(_native.library_path).resolve()
    entries.append((lib, "%s/_vendor/sac/libsac.so" % ADDON))
    if bundle_cffi:
        import cffi
        import pycparser
        import _cffi_backend
        for mod in (cffi, pycparser):
            root = pathlib.Path(mod.__file__).resolve().parent
            for p in _files(root, suffixes=(".py", ".h", ".c", ".so")):
                entries.append((p, "%s/_vendor/%s/%s" % (ADDON, root.name, p.relative_to(root).as_posix())))
        backend = pathlib.Path(_cffi_backend.__file__).resolve()
        entries.append((backend, "%s/_vendor/%s" % (ADDON, backend.name)))

    def write(fh):
        with zipfile.ZipFile(fh, "w", zipfile.ZIP_DEFLATED) as z:
            for src, name in entries:
                z.write(src, name)
    _atomic_write(out, write, overwrite)
    return [name for _, name in entries]
