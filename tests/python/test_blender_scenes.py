"""The Blender side of the bpy tests (test_alembic.py, test_gltf_skin.py, test_blender_addon.py):
scenes built with bpy and Blender's own evaluations, run as a script by the python that has
bpy (``sac.formats._bpy.run_script``), never imported by pytest's process. It holds no tests.

    BPY_PYTHON test_blender_scenes.py OP PARAMS.json

PARAMS.json holds the operation's arguments, output paths included; arrays come back in .npz
files. Positions are in Y-up file coordinates (Blender's (X, Y, Z) is the file's (X, Z, -Y)).
Scenes are kept small (a few hundred vertices, under 20 frames): the tests run on 2 cores.
"""
import json
import math
import os
import sys

import numpy as np


# ----------------------------------------------------------------------------- helpers

def _runner():
    from sac.formats import _bpy_runner
    return _bpy_runner


def grid(nx, ny, size=2.0):
    """An nx-by-ny vertex grid in the XY plane, triangulated: (positions (n, 3), faces (m, 3))."""
    u, v = np.meshgrid(np.linspace(-size / 2, size / 2, nx), np.linspace(-size / 2, size / 2, ny))
    pos = np.stack([u.ravel(), v.ravel(), np.zeros(u.size)], axis=1)
    faces = []
    for y in range(ny - 1):
        for x in range(nx - 1):
            a = y * nx + x
            faces += [(a, a + 1, a + nx + 1), (a, a + nx + 1, a + nx)]
    return pos, np.array(faces)


def cylinder(rings, around, height, radius):
    """A capless tube along +Z from 0 to height: (positions, triangles)."""
    pos, faces = [], []
    for r in range(rings):
        z = height * r / (rings - 1)
        for k in range(around):
            a = 2 * math.pi * k / around
            pos.append((radius * math.cos(a), radius * math.sin(a), z))
    for r in range(rings - 1):
        for k in range(around):
            a, b = r * around + k, r * around + (k + 1) % around
            faces += [(a, b, b + around), (a, b + around, a + around)]
    return np.array(pos, dtype=np.float64), np.array(faces)


def sample(scene, obj, frames):
    """(t, n, 3) Y-up world positions of obj's evaluated mesh at frames, and its triangles."""
    r = _runner()
    pos, tris = r.sample_object(scene, obj, frames, obj.name)
    return r.blender_to_yup(pos), tris


# ----------------------------------------------------------------------------- Alembic

def abc_scene(p):
    """Two objects exported by Blender's Alembic exporter: "Wave" (a triangulated grid with a
    Wave modifier, moved by keyed location) and "Box" (a static cube of quads); or, with
    p["kind"] == "build", one grid whose Build modifier adds faces over time."""
    import bpy
    r = _runner()
    scene = r.empty_scene()
    scene.frame_start, scene.frame_end = 1, p["frames"]
    pos, faces = grid(9, 7)
    wave = r.mesh_object("Wave", faces, pos)
    if p["kind"] == "build":
        mod = wave.modifiers.new("build", "BUILD")
        mod.frame_start, mod.frame_duration = 1, p["frames"] - 1
    else:
        mod = wave.modifiers.new("wave", "WAVE")
        mod.height, mod.width, mod.speed = 0.3, 0.6, 0.2
        wave.location = (0.0, 0.0, 0.0)
        wave.keyframe_insert("location", frame=1)
        wave.location = (0.5, -0.25, 1.0)
        wave.keyframe_insert("location", frame=p["frames"])
        cube = np.array([(x, y, z) for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=np.float64) * 0.5
        quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
        mesh = bpy.data.meshes.new("Box")
        mesh.from_pydata(cube.tolist(), [], quads)
        box = bpy.data.objects.new("Box", mesh)
        box.location = (3.0, 0.0, 0.0)
        scene.collection.objects.link(box)
    frames = list(range(1, p["frames"] + 1))
    out = {}
    if p["kind"] != "build":
        out["wave_frames"], out["wave_faces"] = sample(scene, wave, frames)
    res = bpy.ops.wm.alembic_export(filepath=p["abc"], start=1, end=p["frames"], as_background_job=False)
    assert "FINISHED" in res, res
    np.savez(p["out"], **out)


# ----------------------------------------------------------------------------- glTF

def gltf_eval(p):
    """Blender's glTF importer on p["path"], then the evaluated mesh of the one mesh object (or
    the one named p["node"]) at the times p["times"] (seconds): frames (t, n, 3), Y-up."""
    import bpy
    r = _runner()
    fps = p["fps"]
    scene = r.empty_scene()
    scene.render.fps, scene.render.fps_base = int(round(fps)), int(round(fps)) / fps
    res = bpy.ops.import_scene.gltf(filepath=p["path"], merge_vertices=False)
    assert "FINISHED" in res, res
    meshes = [o for o in bpy.data.objects if o.type == "MESH"]
    if p.get("node") is not None:
        meshes = [o for o in meshes if o.name == p["node"]]
    assert len(meshes) == 1, [o.name for o in bpy.data.objects]
    obj = meshes[0]
    out = np.empty((len(p["times"]), len(obj.data.vertices), 3))
    for i, tm in enumerate(p["times"]):
        # The importer keys glTF time t (seconds) at frame t * fps (its start frame is 0).
        f = tm * fps
        fi = int(math.floor(f + 1e-9))
        scene.frame_set(fi, subframe=min(max(f - fi, 0.0), 0.999999))
        co, polys = r.evaluated_positions(obj, bpy.context.evaluated_depsgraph_get())
        out[i] = co
    np.savez(p["out"], frames=r.blender_to_yup(out), faces=r.fan(*polys))


OPS = {"abc_scene": abc_scene, "gltf_eval": gltf_eval}

if __name__ == "__main__":
    try:
        with open(sys.argv[2]) as f:
            params = json.load(f)
        OPS[sys.argv[1]](params)
    except BaseException as exc:   # noqa: B902  (reported to the test, named)
        _runner().report_error(exc)
        sys.exit(2)
