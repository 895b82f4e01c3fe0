"""The Blender side of the bpy tests (test_alembic.py, test_gltf_skin.py, test_blender_addon.py):
scenes built with bpy and Blender's own evaluations, run as a script by the python that has
bpy (``sac.formats._bpy.run_script``), never imported by pytest's process. It holds no tests.

    BPY_PYTHON test_blender_scenes.py OP PARAMS.json

PARAMS.json holds the operation's arguments, output paths included; arrays come back in .npz
files. Positions are in Y-up file coordinates (Blender's (X, Y, Z) is the file's (X, Z, -Y)).
Scenes are kept small (a few hundred vertices, under 20 frames): the tests run on 2 cores.

doc/img/blender_import_drape.png is ``addon`` with kind "import" (the bundled sample encoded
at STED 0.01, imported by the add-on and rendered with Cycles at its frame 60).
"""
import json
import math
import os
import sys

import numpy as np


# ----------------------------------------------------------------------------- helpers

def _runner():
    """sac/formats/_bpy_runner.py of this source tree, loaded by its path (without sac or libsac)."""
    import importlib.util
    path = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "python", "sac", "formats",
                        "_bpy_runner.py")
    if "_bpy_runner" not in sys.modules:
        spec = importlib.util.spec_from_file_location("_bpy_runner", path)
        sys.modules["_bpy_runner"] = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(sys.modules["_bpy_runner"])
    return sys.modules["_bpy_runner"]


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
    # (the importer also makes an icosphere for the bones' display, used by no scene object)
    meshes = [o for o in scene.objects if o.type == "MESH" and not o.users_collection[0].hide_viewport
              and o.name != "Icosphere"]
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


BONES = {   # name: (head, tail, parent), Blender's Z-up coordinates
    "root": ((0, 0, 0.0), (0, 0, 0.9), None), "spine": ((0, 0, 0.9), (0, 0, 1.8), "root"),
    "head": ((0, 0, 1.8), (0, 0, 2.3), "spine"), "arm.L": ((0.1, 0, 1.6), (1.1, 0, 1.6), "spine"),
    "arm.R": ((-0.1, 0, 1.6), (-1.1, 0, 1.6), "spine"), "leg.L": ((0.25, 0, 0.9), (0.25, 0, 0.0), "root"),
    "leg.R": ((-0.25, 0, 0.9), (-0.25, 0, 0.0), "root")}


def _segment_distance(p, a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    u = np.clip(((p - a) @ (b - a)) / ((b - a) @ (b - a)), 0, 1)
    return np.linalg.norm(p - (a + u[:, None] * (b - a)), axis=1)


def character(p):
    """A character Blender builds: an armature of 7 bones and a body of tubes around them, each
    vertex weighted to its nearest bones (at most 4, as glTF's first set), a shape key, bones
    keyed at frames 1, 6 and 12 (24 fps), exported by Blender's glTF exporter (its actions merged into one
    animation). Writes the
    .glb and the scene's own evaluation: frames (12, n, 3) and the rest positions, Y-up."""
    import bpy
    from mathutils import Quaternion
    r = _runner()
    scene = r.empty_scene()
    scene.render.fps, scene.frame_start, scene.frame_end = 24, 1, 12
    arm_data = bpy.data.armatures.new("Rig")
    arm = bpy.data.objects.new("Rig", arm_data)
    scene.collection.objects.link(arm)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    for name, (head, tail, parent) in BONES.items():
        b = arm_data.edit_bones.new(name)
        b.head, b.tail = head, tail
        if parent:
            b.parent = arm_data.edit_bones[parent]
    bpy.ops.object.mode_set(mode="OBJECT")
    pos, faces = [], []
    for name, (head, tail, _) in BONES.items():
        h, t = np.array(head, float), np.array(tail, float)
        length = np.linalg.norm(t - h)
        cp, cf = cylinder(6, 8, length, 0.12 if name != "head" else 0.2)
        axis = (t - h) / length
        ref = np.array([1.0, 0, 0]) if abs(axis[0]) < 0.9 else np.array([0, 1.0, 0])
        e1 = np.cross(axis, ref)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(axis, e1)
        cf = cf + sum(len(x) for x in pos)
        pos.append(h + cp[:, :1] * e1 + cp[:, 1:2] * e2 + cp[:, 2:3] * axis)
        faces.append(cf)
    pos, faces = np.concatenate(pos), np.concatenate(faces)
    body = r.mesh_object("Body", faces, pos)
    for poly in body.data.polygons:
        poly.use_smooth = True
    dist = np.stack([_segment_distance(pos, h, t) for h, t, _ in BONES.values()], axis=1)
    w = np.exp(-(dist / 0.25) ** 2)
    keep = np.argsort(-w, axis=1)[:, :4]
    for j, name in enumerate(BONES):
        g = body.vertex_groups.new(name=name)
        for v in np.flatnonzero((keep == j).any(axis=1)):
            g.add([int(v)], float(w[v, j] / np.take_along_axis(w[v:v + 1], keep[v:v + 1], 1).sum()), "REPLACE")
    body.parent = arm
    mod = body.modifiers.new("armature", "ARMATURE")
    mod.object = arm
    body.shape_key_add(name="Basis")
    key = body.shape_key_add(name="Bulge")
    for i, v in enumerate(key.data):
        if pos[i, 2] > 1.8:
            v.co = (pos[i, 0] * 1.4, pos[i, 1] * 1.4, pos[i, 2])
    key.value = 0.0
    key.keyframe_insert("value", frame=1)
    key.value = 1.0
    key.keyframe_insert("value", frame=12)
    poses = {1: {}, 6: {"spine": ((0, 1, 0), 0.4), "arm.L": ((1, 0, 0), 0.9), "arm.R": ((0, 0, 1), -0.7),
                        "leg.L": ((1, 0, 0), 0.5), "head": ((0, 0, 1), 0.6)},
             12: {"spine": ((1, 0, 0), -0.3), "arm.L": ((0, 1, 1), -0.8), "arm.R": ((1, 1, 0), 0.9),
                  "leg.R": ((1, 0, 0), -0.6), "head": ((0, 1, 0), -0.4)}}
    for frame, pose in poses.items():
        for name, pb in arm.pose.bones.items():
            axis, angle = pose.get(name, ((0, 0, 1), 0.0))
            pb.rotation_mode = "QUATERNION"
            pb.rotation_quaternion = Quaternion(axis, angle)
            pb.keyframe_insert("rotation_quaternion", frame=frame)
        arm.pose.bones["root"].location = (0.0, 0.3 * (frame - 1) / 11, 0.0)
        arm.pose.bones["root"].keyframe_insert("location", frame=frame)
    frames, _ = sample(scene, body, list(range(1, 13)))
    res = bpy.ops.export_scene.gltf(filepath=p["glb"], export_format="GLB", export_animations=True,
                                    export_skins=True, export_morph=True, export_yup=True,
                                    export_animation_mode="ACTIVE_ACTIONS")   # one animation: bones and shape key
    assert "FINISHED" in res, res
    np.savez(p["out"], frames=frames, rest=r.blender_to_yup(pos), faces=faces)


# ----------------------------------------------------------------------------- the add-on

def _limb(r, scene):
    """A tube on a two-bone armature, the upper bone keyed, and a keyed shape key."""
    import bpy
    from mathutils import Quaternion
    pos, faces = cylinder(11, 8, 2.0, 0.2)
    body = r.mesh_object("Limb", faces, pos)
    arm_data = bpy.data.armatures.new("Bones")
    arm = bpy.data.objects.new("Bones", arm_data)
    scene.collection.objects.link(arm)
    bpy.context.view_layer.objects.active = arm
    bpy.ops.object.mode_set(mode="EDIT")
    lower = arm_data.edit_bones.new("lower")
    lower.head, lower.tail = (0, 0, 0), (0, 0, 1)
    upper = arm_data.edit_bones.new("upper")
    upper.head, upper.tail, upper.parent = (0, 0, 1), (0, 0, 2), lower
    bpy.ops.object.mode_set(mode="OBJECT")
    w_up = np.clip((pos[:, 2] - 0.7) / 0.6, 0, 1)
    g_lo, g_up = body.vertex_groups.new(name="lower"), body.vertex_groups.new(name="upper")
    for v in range(len(pos)):
        g_lo.add([v], float(1 - w_up[v]), "REPLACE")
        g_up.add([v], float(w_up[v]), "REPLACE")
    body.modifiers.new("armature", "ARMATURE").object = arm
    body.shape_key_add(name="Basis")
    key = body.shape_key_add(name="Thick")
    for i, v in enumerate(key.data):
        v.co = (pos[i, 0] * 1.5, pos[i, 1] * 1.5, pos[i, 2])
    for f, angle, thick in ((1, 0.0, 0.0), (10, 1.3, 1.0)):
        pb = arm.pose.bones["upper"]
        pb.rotation_mode = "QUATERNION"
        pb.rotation_quaternion = Quaternion((1, 0, 0), angle)
        pb.keyframe_insert("rotation_quaternion", frame=f)
        arm.pose.bones["lower"].rotation_mode = "QUATERNION"
        arm.pose.bones["lower"].rotation_quaternion = Quaternion((0, 1, 0), angle / 3)
        arm.pose.bones["lower"].keyframe_insert("rotation_quaternion", frame=f)
        key.value = thick
        key.keyframe_insert("value", frame=f)
    return body


def _cloth(r, scene):
    """A 12 x 12 sheet at z = 1 under a cloth simulation, one edge pinned."""
    pos, faces = grid(12, 12)
    pos[:, 2] = 1.0
    body = r.mesh_object("Cloth", faces, pos)
    pin = body.vertex_groups.new(name="pin")
    pin.add([int(v) for v in np.flatnonzero(pos[:, 1] > 0.99)], 1.0, "REPLACE")
    mod = body.modifiers.new("cloth", "CLOTH")
    mod.settings.quality = 3
    mod.settings.vertex_group_mass = "pin"
    mod.point_cache.frame_start, mod.point_cache.frame_end = 1, scene.frame_end
    return body


def _render(scene, obj, path):
    """A small Cycles (CPU) still of obj at the scene's current frame."""
    import bpy
    cam = bpy.data.objects.new("Camera", bpy.data.cameras.new("Camera"))
    scene.collection.objects.link(cam)
    scene.camera = cam
    lo, hi = np.array(obj.bound_box).min(0), np.array(obj.bound_box).max(0)
    centre, size = (lo + hi) / 2, float(np.max(hi - lo))
    cam.location = (centre[0] + 0.8 * size, centre[1] - 1.5 * size, centre[2] + 1.1 * size)
    direction = np.array(centre) - np.array(cam.location)
    from mathutils import Vector
    cam.rotation_euler = Vector(direction).to_track_quat("-Z", "Y").to_euler()
    sun = bpy.data.objects.new("Sun", bpy.data.lights.new("Sun", "SUN"))
    sun.rotation_euler = (1.0, 0.2, 1.1)
    sun.data.energy = 4.0
    scene.collection.objects.link(sun)
    mat = bpy.data.materials.new("clay")
    mat.diffuse_color = (0.8, 0.45, 0.25, 1.0)
    mat.use_nodes = True
    mat.node_tree.nodes["Principled BSDF"].inputs["Base Color"].default_value = (0.8, 0.45, 0.25, 1.0)
    obj.data.materials.append(mat)
    for poly in obj.data.polygons:
        poly.use_smooth = True
    world = bpy.data.worlds.new("World")
    world.color = (0.35, 0.37, 0.42)
    scene.world = world
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = 16
    scene.render.resolution_x, scene.render.resolution_y, scene.render.resolution_percentage = 480, 300, 100
    scene.render.image_settings.file_format = "PNG"
    scene.render.image_settings.color_mode = "RGB"
    scene.render.filepath = path
    bpy.ops.render.render(write_still=True)


def addon(p):
    """Installs the add-on from its zip, builds a scene (kind "armature", "cloth" or "build"),
    exports the object's evaluated frames with File > Export > libsac, imports the .sac back
    with File > Import > libsac and plays it: the scene's own evaluation, the imported mesh
    at every frame in order and at frames out of order, and the export's figures."""
    import bpy
    import addon_utils    # (importable once bpy is)
    r = _runner()
    scene = r.empty_scene()
    res = bpy.ops.preferences.addon_install(filepath=p["zip"], overwrite=True)
    assert "FINISHED" in res, res
    mod = addon_utils.enable("sac_libsac", default_set=True, handle_error=None)
    assert mod is not None and hasattr(bpy.ops.export_scene, "libsac"), "the add-on did not register"
    scene.frame_start, scene.frame_end = 1, p["frames"]
    if p["kind"] == "import":     # only play (and render) the clip at p["sac"]
        bpy.ops.import_scene.libsac(filepath=p["sac"])
        clip = bpy.context.view_layer.objects.active
        scene.frame_set(p["frames"])
        _render(scene, clip, p["render"])
        return
    if p["kind"] == "armature":
        obj = _limb(r, scene)
    elif p["kind"] == "cloth":
        obj = _cloth(r, scene)
    else:
        pos, faces = grid(6, 6)
        obj = r.mesh_object("Growing", faces, pos)
        obj.modifiers.new("build", "BUILD").frame_duration = p["frames"] - 1
    frames = list(range(1, p["frames"] + 1))
    out = {}
    if p["kind"] != "build":
        out["scene"], out["faces"] = sample(scene, obj, frames)
    for o in scene.objects:
        o.select_set(o == obj)
    bpy.context.view_layer.objects.active = obj
    try:
        bpy.ops.export_scene.libsac(filepath=p["sac"], target=p["target"], value=p["value"], mode=p["mode"])
    except RuntimeError as exc:    # an operator's ERROR report, in background mode
        out["export_error"] = np.array(str(exc))
        np.savez(p["out"], **out)
        return
    out["figures"] = np.array(json.dumps(scene["libsac_export"].to_dict()))
    obj.hide_set(True)
    scene.frame_set(1)
    bpy.ops.import_scene.libsac(filepath=p["sac"])
    clip = bpy.context.view_layer.objects.active
    assert clip is not obj and clip["sac_path"] == os.path.abspath(p["sac"])

    def shown():
        co = np.empty(len(clip.data.vertices) * 3, dtype=np.float32)
        clip.data.vertices.foreach_get("co", co)
        return r.blender_to_yup(co.reshape(-1, 3).astype(np.float64))
    played = []
    for f in frames:
        scene.frame_set(f)
        played.append(shown())
    out["played"] = np.array(played)
    out["scrub_frames"] = np.array([7, 3, p["frames"], 1, 5, 5, 2])
    scrubbed = []
    for f in out["scrub_frames"]:
        scene.frame_set(int(f))
        scrubbed.append(shown())
    out["scrubbed"] = np.array(scrubbed)
    entry = mod._DECODERS[os.path.abspath(p["sac"])]
    out["held"] = np.array([type(entry["decoder"]).__name__, type(entry["decoder"]).__module__])
    if p.get("render"):
        scene.frame_set(p["frames"])
        _render(scene, clip, p["render"])
    np.savez(p["out"], **out)


OPS = {"abc_scene": abc_scene, "gltf_eval": gltf_eval, "character": character, "addon": addon}

if __name__ == "__main__":
    try:
        with open(sys.argv[2]) as f:
            params = json.load(f)
        OPS[sys.argv[1]](params)
    except BaseException as exc:   # noqa: B902  (reported to the test, named)
        _runner().report_error(exc)
        sys.exit(2)
