"""Blender as a Python module (``bpy``), run in a process of its own.

bpy (4.5, CPython 3.11) pins numpy < 2, so it lives in a virtual environment of its own
(``tools/setup_bpy.sh`` makes ``build-bpy/venv``) and this process never imports it: the
work is done by ``_bpy_runner.py`` (or a caller's script) run by that environment's python,
with arrays passed through .npz files in a temporary folder.

The interpreter used, in order: ``$SAC_BPY_PYTHON`` (a python that can import bpy; an empty
value means "none"), this interpreter when it can import bpy, ``build-bpy/venv/bin/python``
in the source tree this package runs from (editable installs), once ``tools/setup_bpy.sh``
has checked it (``build-bpy/venv/.sac-bpy-ok``).
"""
import importlib.util
import json
import os
import pathlib
import subprocess
import sys
import tempfile

import numpy as np

RUNNER = pathlib.Path(__file__).resolve().with_name("_bpy_runner.py")
#: The bpy release the project pins (tools/setup_bpy.sh); others may work.
BPY_VERSION = "4.5.4"
_MISSING = ("%s needs bpy (Blender as a Python module): bpy==" + BPY_VERSION + " needs CPython "
            "3.11 and numpy<2, so give it a virtual environment of its own (bash tools/setup_bpy.sh "
            "makes build-bpy/venv) or set SAC_BPY_PYTHON to a python that can import bpy")
_found = {}


def _source_tree_venv():
    root = pathlib.Path(__file__).resolve().parents[3]   # formats -> sac -> python -> repo
    venv = root / "build-bpy" / "venv"
    p = venv / "bin" / "python"
    # tools/setup_bpy.sh leaves .sac-bpy-ok once bpy imports there: an interrupted install is not taken
    return str(p) if p.exists() and (venv / ".sac-bpy-ok").exists() else None


def why_not():
    """Why python() is None, in a sentence (for skip reasons and errors)."""
    if os.environ.get("SAC_BPY_PYTHON") == "":
        return "SAC_BPY_PYTHON is set and empty: bpy is switched off"
    return "no python with bpy (Blender as a module): bash tools/setup_bpy.sh makes build-bpy/venv, or set SAC_BPY_PYTHON"


def python():
    """The path of a python that can import bpy, or None (see the module's doc for the order)."""
    env = os.environ.get("SAC_BPY_PYTHON")
    if env is not None:
        return env or None
    if "self" not in _found:
        # bpy as a module (a file); inside Blender itself bpy is built in and sys.executable is
        # Blender's bundled python, which cannot import it
        spec = importlib.util.find_spec("bpy")
        _found["self"] = spec is not None and spec.origin not in (None, "built-in")
    if _found["self"]:
        return sys.executable
    return _source_tree_venv()


def require(what):
    """python(), or ImportError naming bpy and how to install it; ``what`` names the caller
    ("Alembic files")."""
    p = python()
    if p is None:
        raise ImportError(_MISSING % what)
    return p


def child_env():
    """The environment for a bpy child process: this package importable (its folder first on
    PYTHONPATH) and the same libsac library (SAC_LIBRARY), so that scripts may ``import sac``."""
    env = dict(os.environ)
    pkg_parent = str(pathlib.Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = os.pathsep.join([pkg_parent] + [p for p in env.get("PYTHONPATH", "").split(os.pathsep) if p])
    try:
        from .._native import library_path
        env.setdefault("SAC_LIBRARY", library_path)
    except ImportError:
        pass
    env.setdefault("OPENBLAS_NUM_THREADS", "1")
    return env


def run_script(what, script, args, timeout=600):
    """Runs ``script`` with ``args`` under the bpy python; returns its CompletedProcess.

    The script reports failure by exiting non-zero after writing ``{"error": ..., "type":
    ...}`` as JSON to the file named by ``$SAC_BPY_ERROR``; that becomes a ValueError (type
    "ValueError"), FileNotFoundError or RuntimeError here. A crash without that file is a
    RuntimeError with the tail of its output."""
    py = require(what)
    with tempfile.TemporaryDirectory(prefix="sac-bpy-") as tmp:
        err_file = os.path.join(tmp, "error.json")
        env = child_env()
        env["SAC_BPY_ERROR"] = err_file
        try:
            proc = subprocess.run([py, str(script)] + [str(a) for a in args], env=env, timeout=timeout,
                                  stdin=subprocess.DEVNULL, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
        except subprocess.TimeoutExpired as exc:
            raise RuntimeError("%s: Blender (bpy) did not finish in %d s" % (what, timeout)) from exc
        if proc.returncode != 0:
            if os.path.exists(err_file):
                with open(err_file) as f:
                    e = json.load(f)
                cls = {"ValueError": ValueError, "FileNotFoundError": FileNotFoundError,
                       "FileExistsError": FileExistsError}.get(e.get("type"), RuntimeError)
                raise cls(e["error"])
            tail = proc.stdout.decode(errors="replace")[-2000:]
            raise RuntimeError("%s: the Blender (bpy) process %s failed with status %d:\n%s"
                               % (what, py, proc.returncode, tail))
        return proc


def call(what, op, arrays=None, timeout=600, **params):
    """Runs ``_bpy_runner.py``'s ``op`` with ``params`` (JSON) and ``arrays`` (numpy, through
    an .npz); returns (result dict, arrays dict) of what it wrote."""
    with tempfile.TemporaryDirectory(prefix="sac-bpy-") as tmp:
        job = {"op": op, "params": params, "in": None, "out": os.path.join(tmp, "out.npz"),
               "result": os.path.join(tmp, "result.json")}
        if arrays:
            job["in"] = os.path.join(tmp, "in.npz")
            np.savez(job["in"], **arrays)
        with open(os.path.join(tmp, "job.json"), "w") as f:
            json.dump(job, f)
        run_script(what, RUNNER, [os.path.join(tmp, "job.json")], timeout=timeout)
        with open(job["result"]) as f:
            result = json.load(f)
        out = {}
        if os.path.exists(job["out"]):
            with np.load(job["out"]) as z:
                out = {k: z[k] for k in z.files}
        return result, out
