"""Alembic (.abc) through sac.load / sac.save and the command line: round trips, a cache
written by Blender's own exporter (two objects, one chosen by name; quads; an animated
transform), a mesh whose topology changes, and the error without bpy.

Alembic goes through bpy in a process of its own (sac.formats._bpy): these tests skip,
saying why, where no python with bpy is found (tools/setup_bpy.sh makes one)."""
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import sac
from sac.formats import _bpy

from conftest import make_animation

SCENES = pathlib.Path(__file__).resolve().with_name("test_blender_scenes.py")
needs_bpy = pytest.mark.skipif(_bpy.python() is None, reason=_bpy.why_not())


def blender(op, tmp_path, **params):
    """Runs test_blender_scenes.py's op under bpy; returns the arrays it wrote."""
    params["out"] = str(tmp_path / (op + "_out.npz"))
    job = tmp_path / (op + ".json")
    job.write_text(json.dumps(params))
    _bpy.run_script("the test scene", SCENES, [op, job])
    with np.load(params["out"]) as z:
        return {k: z[k] for k in z.files}


def same_triangles(a, b):
    """True when the triangle lists match up to the rotation of each triangle's corners."""
    def canon(f):
        f = np.asarray(f)
        k = np.argmin(f, axis=1)
        return np.stack([f[np.arange(len(f)), (k + i) % 3] for i in range(3)], axis=1)
    return a.shape == b.shape and np.array_equal(canon(a), canon(b))


@needs_bpy
def test_round_trip_is_exact(tmp_path):
    faces, frames = make_animation(nx=6, ny=5, t=7)
    path = tmp_path / "clip.abc"
    assert sac.save(path, faces, frames) == [str(path)]
    f2, x2 = sac.load(path)
    assert np.array_equal(f2, faces)
    assert x2.dtype == np.float32 and np.array_equal(x2, frames)
    # Blender's axes: the file holds (x, z, -y) of what was given, and reads back the same
    p2 = tmp_path / "zup.abc"
    sac.save(p2, faces, frames, axes="blender", fps=30)
    _, as_file = sac.load(p2, fps=30)
    assert np.array_equal(as_file, np.stack([frames[..., 0], frames[..., 2], -frames[..., 1]], -1))
    _, back = sac.load(p2, axes="blender", fps=30)
    assert np.array_equal(back, frames)
    # one frame is a mesh without animation
    sac.save(tmp_path / "one.abc", faces, frames[:1])
    assert np.array_equal(sac.load(tmp_path / "one.abc")[1], frames[:1])


@needs_bpy
def test_save_never_overwrites_and_checks_its_arguments(tmp_path):
    faces, frames = make_animation(t=3)
    path = tmp_path / "clip.abc"
    path.write_bytes(b"keep")
    with pytest.raises(FileExistsError):
        sac.save(path, faces, frames)
    assert path.read_bytes() == b"keep"
    with pytest.raises(ValueError, match="fps"):
        sac.save(tmp_path / "b.abc", faces, frames, fps=0)
    with pytest.raises(ValueError, match="axes"):
        sac.save(tmp_path / "b.abc", faces, frames, axes="x-up")
    assert not (tmp_path / "b.abc").exists()
    sac.save(path, faces, frames, overwrite=True)
    assert np.array_equal(sac.load(path)[1], frames)
    assert sorted(os.listdir(tmp_path)) == ["clip.abc"]      # no temporary file left


@pytest.fixture(scope="module")
def blender_cache(tmp_path_factory):
    """(path of a .abc that Blender's exporter wrote, Blender's evaluation of its scene)."""
    tmp = tmp_path_factory.mktemp("abc")
    abc = tmp / "scene.abc"
    return abc, blender("abc_scene", tmp, abc=str(abc), frames=6, kind="two")


@needs_bpy
def test_a_cache_written_by_blender(blender_cache):
    """Blender's exporter, two objects: the one named is read, at every frame, in world space
    (its keyed location included), matching Blender's evaluation of the scene it came from."""
    abc, ref = blender_cache
    with pytest.raises(ValueError, match="2 mesh objects.*'Box'.*'Wave'"):
        sac.load(abc)
    faces, frames = sac.load(abc, object="Wave")
    assert frames.shape == ref["wave_frames"].shape == (6, 63, 3)
    extent = np.ptp(ref["wave_frames"].reshape(-1, 3), axis=0).max()
    assert np.abs(frames - ref["wave_frames"]).max() <= 1e-6 * extent
    assert same_triangles(faces, ref["wave_faces"])
    assert np.abs(frames[-1] - frames[0]).max() > 0.5        # it moves: the frames are not all frame 0
    bf, bx = sac.load(abc, object="Box")
    assert bf.shape == (12, 3) and bx.shape == (6, 8, 3)     # 6 quads, fan-triangulated
    assert np.array_equal(bx[0], bx[-1])
    assert np.allclose(bx[0].mean(axis=0), [3.0, 0.0, 0.0], atol=1e-6)   # Blender's +X is the file's +X
    with pytest.raises(ValueError, match="no mesh object named 'Cloth'.*'Box', 'Wave'"):
        sac.load(abc, object="Cloth")


@needs_bpy
def test_command_line_encode_and_decode(tmp_path, blender_cache):
    abc, ref = blender_cache
    run = lambda *a: subprocess.run([sys.executable, "-m", "sac", "-q"] + [str(x) for x in a],
                                    capture_output=True, text=True)
    r = run("encode", abc, tmp_path / "clip.sac")
    assert r.returncode == 1 and "pass object=" in r.stderr and not (tmp_path / "clip.sac").exists()
    r = run("encode", abc, tmp_path / "clip.sac", "--object", "Wave", "--target-sted", "0.01")
    assert r.returncode == 0, r.stderr
    data = (tmp_path / "clip.sac").read_bytes()
    faces, decoded = sac.decode(data)
    assert decoded.shape == ref["wave_frames"].shape
    assert sac.sted(faces, ref["wave_frames"].astype(np.float32), decoded) <= 0.01 * 1.05
    r = run("decode", tmp_path / "clip.sac", tmp_path / "out.abc")
    assert r.returncode == 0, r.stderr
    f2, x2 = sac.load(tmp_path / "out.abc")
    assert np.array_equal(f2, faces) and np.array_equal(x2, decoded)


@needs_bpy
def test_topology_change_names_the_frame(tmp_path):
    abc = tmp_path / "build.abc"
    blender("abc_scene", tmp_path, abc=str(abc), frames=5, kind="build")
    with pytest.raises(ValueError, match=r"'Wave' changes topology at frame 2"):
        sac.load(abc)


@needs_bpy
def test_bad_input_is_named(tmp_path):
    with pytest.raises(FileNotFoundError):
        sac.load(tmp_path / "missing.abc")
    bad = tmp_path / "bad.abc"
    bad.write_bytes(b"not an alembic archive" * 10)
    with pytest.raises((ValueError, RuntimeError), match="bad.abc"):
        sac.load(bad)


def test_without_bpy_the_error_names_it(tmp_path, monkeypatch):
    monkeypatch.setenv("SAC_BPY_PYTHON", "")
    faces, frames = make_animation(t=2)
    with pytest.raises(ImportError, match="bpy.*setup_bpy.sh"):
        sac.save(tmp_path / "a.abc", faces, frames)
    assert not (tmp_path / "a.abc").exists()
    (tmp_path / "a.abc").write_bytes(b"an archive")
    with pytest.raises(ImportError, match="bpy"):
        sac.load(tmp_path / "a.abc")
