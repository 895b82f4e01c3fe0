"""The bpy side of sac.formats._bpy: run as ``BPY_PYTHON _bpy_runner.py JOB.json`` by a python
that can import bpy (this file imports neither sac nor anything outside bpy and numpy).

JOB.json: {"op": name, "params": {...}, "in": an .npz of input arrays or null, "out": the
.npz to write, "result": the JSON file to write}. On an error the message goes, as JSON
{"error", "type"}, to $SAC_BPY_ERROR and the exit status is 2.

Axes: Alembic files are Y-up (Maya, Houdini, and Blender's own exporter, which turns its Z-up
scene Y-up). Blender's scene coordinates (X, Y, Z) are the file's (X, Z, -Y). The helpers
(the evaluated mesh, fan triangles, axes) also serve the tests' Blender scripts.
"""
import json
import os
import struct
import sys
import tempfile
import traceback

import numpy as np


class Refused(ValueError):
    """An input the operation refuses (reported to the caller as ValueError)."""


def blender_to_yup(p):
    """(..., 3) Blender Z-up coordinates -> the Y-up coordinates of the file."""
    return np.stack([p[..., 0], p[..., 2], -p[..., 1]], axis=-1)


def yup_to_blender(p):
    return np.stack([p[..., 0], -p[..., 2], p[..., 1]], axis=-1)


def empty_scene():
    import bpy
    bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


def polygons_of(mesh):
    """(counts, flat vertex indices) of a bpy Mesh's polygons."""
    counts = np.empty(len(mesh.polygons), dtype=np.int64)
    mesh.polygons.foreach_get("loop_total", counts)
    flat = np.empty(len(mesh.loops), dtype=np.int64)
    mesh.loops.foreach_get("vertex_index", flat)
    return counts, flat


def fan(counts, flat):
    """Fan triangles (v0, vi, vi+1) of polygons, in order."""
    starts = np.concatenate([[0], np.cumsum(counts)[:-1]])
    tris = [np.stack([np.full(c - 2, flat[s]), flat[s + 1:s + c - 1], flat[s + 2:s + c]], axis=1)
            for s, c in zip(starts, counts) if c >= 3]
    return np.concatenate(tris) if tris else np.zeros((0, 3), np.int64)


def evaluated_positions(obj, depsgraph, world=True):
    """The evaluated mesh of obj now: (positions float64 (n, 3) in world space (or the
    object's space), (counts, flat))."""
    ev = obj.evaluated_get(depsgraph)
    mesh = ev.to_mesh()
    try:
        co = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
        mesh.vertices.foreach_get("co", co)
        co = co.reshape(-1, 3).astype(np.float64)
        if world:
            m = np.array(ev.matrix_world, dtype=np.float64)
            co = co @ m[:3, :3].T + m[:3, 3]
        return co, polygons_of(mesh)
    finally:
        ev.to_mesh_clear()


def sample_object(scene, obj, frames, what, world=True):
    """Positions (t, n, 3) of obj's evaluated mesh at each scene frame, and its triangles; a
    frame whose polygons differ from the first frame's is refused, naming it."""
    import bpy
    out, first = None, None
    for i, f in enumerate(frames):
        scene.frame_set(int(f))
        co, (counts, flat) = evaluated_positions(obj, bpy.context.evaluated_depsgraph_get(), world)
        if first is None:
            first = (counts, flat)
            out = np.empty((len(frames), len(co), 3), dtype=np.float64)
        elif len(co) != out.shape[1] or not (np.array_equal(counts, first[0]) and np.array_equal(flat, first[1])):
            raise Refused("%s: the mesh of %r changes topology at frame %d (%d vertices, %d polygons; "
                          "frame %d has %d vertices, %d polygons): a vertex cache needs the same mesh in "
                          "every frame" % (what, obj.name, int(f), len(co), len(counts), int(frames[0]),
                                           out.shape[1], len(first[0])))
        out[i] = co
    return out, fan(*first)


# ----------------------------------------------------------------------------- Alembic

def abc_read(params, arrays):
    import bpy
    path = params["path"]
    scene = empty_scene()
    scene.render.fps, scene.render.fps_base = int(round(params["fps"])), int(round(params["fps"])) / params["fps"]
    scene.frame_start = scene.frame_end = 0   # kept by the import when nothing is animated: one frame
    res = bpy.ops.wm.alembic_import(filepath=path, as_background_job=False, set_frame_range=True)
    if "FINISHED" not in res:
        raise Refused("%s: Blender could not read it as Alembic" % path)
    meshes = sorted([o for o in bpy.data.objects if o.type == "MESH"], key=lambda o: o.name)
    if not meshes:
        raise Refused("%s: the Alembic archive holds no mesh (PolyMesh) (objects: %s)"
                      % (path, ", ".join(repr(o.name) for o in bpy.data.objects) or "none"))
    names = [o.name for o in meshes]
    want = params.get("object")
    if want is not None:
        hits = [o for o in meshes if o.name == want]
        if not hits:
            raise Refused("%s: no mesh object named %r (meshes: %s)" % (path, want, ", ".join(map(repr, names))))
        obj = hits[0]
    elif len(meshes) == 1:
        obj = meshes[0]
    else:
        raise Refused("%s: %d mesh objects (%s): pass object= (--object on the command line) to choose"
                      % (path, len(meshes), ", ".join(map(repr, names))))
    frames = list(range(scene.frame_start, scene.frame_end + 1))
    pos, tris = sample_object(scene, obj, frames, path)
    if params.get("axes", "file") == "file":
        pos = blender_to_yup(pos)
    return ({"object": obj.name, "objects": names, "frame_start": scene.frame_start,
             "frame_end": scene.frame_end},
            {"faces": tris.astype(np.int32), "frames": pos.astype(np.float32)})


def write_pc2(path, frames, start=0.0, rate=1.0):
    t, n = frames.shape[:2]
    with open(path, "wb") as f:
        f.write(b"POINTCACHE2\0" + struct.pack("<iiffi", 1, n, float(start), float(rate), t))
        f.write(np.ascontiguousarray(frames, dtype="<f4").tobytes())


def mesh_object(name, faces, positions):
    import bpy
    mesh = bpy.data.meshes.new(name)
    mesh.from_pydata(positions.tolist(), [], faces.tolist())
    mesh.validate(clean_customdata=False)
    mesh.update()
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def abc_write(params, arrays):
    """The frames as a mesh driven by a Mesh Cache modifier (a PC2 file in a temporary
    folder), exported by Blender's Alembic exporter at scene frames start .. start+t-1."""
    import bpy
    faces, frames = arrays["faces"], arrays["frames"].astype(np.float64)
    if params.get("axes", "file") == "file":
        frames = yup_to_blender(frames)
    t = len(frames)
    start = int(params.get("start", 0))
    scene = empty_scene()
    scene.render.fps, scene.render.fps_base = int(round(params["fps"])), int(round(params["fps"])) / params["fps"]
    scene.frame_start, scene.frame_end = start, start + t - 1
    obj = mesh_object(params["name"], faces, frames[0])
    if len(obj.data.vertices) != frames.shape[1] or len(obj.data.polygons) != len(faces):
        raise Refused("save: Blender dropped vertices or faces of the mesh (duplicate or degenerate "
                      "triangles?): %d vertices, %d triangles in, %d and %d kept"
                      % (frames.shape[1], len(faces), len(obj.data.vertices), len(obj.data.polygons)))
    with tempfile.TemporaryDirectory(prefix="sac-abc-") as tmp:
        if t > 1:
            pc2 = os.path.join(tmp, "frames.pc2")
            write_pc2(pc2, frames.astype(np.float32))
            mod = obj.modifiers.new("sac frames", "MESH_CACHE")
            mod.cache_format, mod.filepath = "PC2", pc2
            mod.frame_start = float(start)
            mod.forward_axis, mod.up_axis = "POS_Y", "POS_Z"
        res = bpy.ops.wm.alembic_export(filepath=params["path"], start=start, end=start + t - 1,
                                        selected=False, as_background_job=False, triangulate=False,
                                        uvs=False, normals=False, face_sets=False, export_hair=False,
                                        export_particles=False, evaluation_mode="RENDER")
        if "FINISHED" not in res:
            raise Refused("save: Blender's Alembic export failed for %s" % params["path"])
    return {"frames": t}, {}


OPS = {"abc_read": abc_read, "abc_write": abc_write}


def report_error(exc):
    err = os.environ.get("SAC_BPY_ERROR")
    kind = "ValueError" if isinstance(exc, ValueError) else type(exc).__name__
    msg = str(exc) if isinstance(exc, (ValueError, OSError)) else "".join(
        traceback.format_exception(type(exc), exc, exc.__traceback__))
    if err:
        with open(err, "w") as f:
            json.dump({"error": msg, "type": kind}, f)
    print(msg, file=sys.stderr)


def main(job_path):
    with open(job_path) as f:
        job = json.load(f)
    arrays = {}
    if job.get("in"):
        with np.load(job["in"]) as z:
            arrays = {k: z[k] for k in z.files}
    result, out = OPS[job["op"]](job["params"], arrays)
    if out:
        np.savez(job["out"], **out)
    with open(job["result"], "w") as f:
        json.dump(result, f)


if __name__ == "__main__":
    try:
        main(sys.argv[1])
    except BaseException as exc:   # noqa: B902  (every failure goes back to the caller, named)
        report_error(exc)
        sys.exit(2)
