"""libsac for Blender: File > Import > libsac (.sac) and File > Export > libsac (.sac).

Import: the clip becomes a mesh whose vertices follow the decoded frames on playback and
scrubbing. A frame-change handler drives one ``sac.Decoder`` per clip (the stream in memory,
one frame decoded at a time; ``seek`` for jumps: a jump backwards decodes again from the
I-frame at or before it), so the clip is never decoded whole. The object keeps the clip's
path in its custom properties ``sac_path``, ``sac_frame_start``, ``sac_up`` and plays again
after the .blend file is reopened, as long as the .sac is where it was.

Export: the evaluated mesh of the active object (modifiers, armatures, shape keys and
simulations applied; in world space) at every frame of the scene's range, encoded with the
target quality (STED, KG or bpvf) or grid step and the mode given, with Blender's progress
bar. A mesh whose topology changes between frames is refused, naming the first such frame.
The figures of the last export (bytes, bpvf, KG, STED) are left in the scene's custom
property ``libsac_export``, for scripts.

Axes: .sac clips are Y-up by default, like glTF, Alembic and the USD files sac writes
(``up`` "Y": Blender's (X, Y, Z) is the clip's (X, Z, -Y)); "Z" keeps Blender's axes.

The add-on carries the ``sac`` package and libsac in ``_vendor`` (see ``sac.blender``).
"""
import os
import sys

import bpy
from bpy.app.handlers import persistent
from bpy.props import EnumProperty, FloatProperty, IntProperty, StringProperty
from bpy_extras.io_utils import ExportHelper, ImportHelper

bl_info = {
    "name": "libsac (.sac mesh animations)",
    "author": "libsac",
    "version": (1, 0, 0),
    "blender": (4, 2, 0),
    "location": "File > Import > libsac (.sac), File > Export > libsac (.sac)",
    "description": "Compress the evaluated mesh of an object into a .sac clip, and play .sac clips",
    "category": "Import-Export",
}

_VENDOR = os.path.join(os.path.dirname(os.path.abspath(__file__)), "_vendor")


def _sac():
    """The sac package: the one carried in _vendor first (it matches the libsac beside it)."""
    if os.path.isdir(_VENDOR) and _VENDOR not in sys.path:
        sys.path.insert(0, _VENDOR)
    import sac
    return sac


def _np():
    import numpy
    return numpy


def _to_blender(p, up):
    np = _np()
    return p if up == "Z" else np.stack([p[:, 0], -p[:, 2], p[:, 1]], axis=1)


def _from_blender(p, up):
    np = _np()
    return p if up == "Z" else np.stack([p[..., 0], p[..., 2], -p[..., 1]], axis=-1)


# ----------------------------------------------------------------------------- playback

#: path -> {"decoder": sac.Decoder, "mtime": float, "buf": (n, 3) float32}
_DECODERS = {}


def _decoder(path):
    st = os.stat(path)
    entry = _DECODERS.get(path)
    if entry is None or entry["mtime"] != st.st_mtime:
        sac = _sac()
        with open(path, "rb") as f:
            dec = sac.Decoder(f.read())
        entry = {"decoder": dec, "mtime": st.st_mtime,
                 "buf": _np().empty((dec.nverts, 3), dtype=_np().float32)}
        _DECODERS[path] = entry
    return entry


def show_frame(obj, frame):
    """Puts the clip's frame for scene frame ``frame`` into obj's mesh (clamped to the clip);
    returns the clip's frame index. Decodes one frame, seeking when it is not the next."""
    path = bpy.path.abspath(obj["sac_path"])
    entry = _decoder(path)
    dec = entry["decoder"]
    i = min(max(int(frame) - int(obj.get("sac_frame_start", 1)), 0), dec.nframes - 1)
    if obj.get("_sac_shown") == i and obj.get("_sac_mesh") == obj.data.name:
        return i
    if dec.position != i:
        dec.seek(i)
    co = dec.next_frame(entry["buf"])
    mesh = obj.data
    if len(mesh.vertices) != dec.nverts:
        raise ValueError("%s has %d vertices, the clip %s %d" % (obj.name, len(mesh.vertices), path, dec.nverts))
    mesh.vertices.foreach_set("co", _to_blender(co, obj.get("sac_up", "Y")).astype("float32").ravel())
    mesh.update()
    obj["_sac_shown"], obj["_sac_mesh"] = i, mesh.name
    return i


@persistent
def _on_frame_change(scene, depsgraph=None):
    for obj in scene.objects:
        if obj.type == "MESH" and "sac_path" in obj:
            try:
                show_frame(obj, scene.frame_current)
            except (OSError, ValueError) as exc:   # a missing or damaged clip: say so once, keep playing
                if obj.get("_sac_error") != str(exc):
                    obj["_sac_error"] = str(exc)
                    print("libsac: %s: %s" % (obj.name, exc))


@persistent
def _on_load(*_):
    for entry in _DECODERS.values():
        entry["decoder"].close()
    _DECODERS.clear()
    for scene in bpy.data.scenes:
        for obj in scene.objects:
            if "_sac_shown" in obj:
                del obj["_sac_shown"]


class ImportSac(bpy.types.Operator, ImportHelper):
    """Import a libsac clip as a mesh that plays its frames"""
    bl_idname = "import_scene.libsac"
    bl_label = "Import libsac"
    bl_options = {"REGISTER", "UNDO"}
    filename_ext = ".sac"
    filter_glob: StringProperty(default="*.sac", options={"HIDDEN"})
    up: EnumProperty(name="Up axis of the clip", default="Y",
                     items=[("Y", "Y up", "the clip is Y-up (glTF, Alembic, Maya, Houdini)"),
                            ("Z", "Z up", "the clip is in Blender's axes")])
    frame_start: IntProperty(name="Start frame", default=1, description="the scene frame of the clip's frame 0")
    set_frame_range: bpy.props.BoolProperty(name="Set the scene's frame range", default=True)

    def execute(self, context):
        path = os.path.abspath(bpy.path.abspath(self.filepath))
        try:
            entry = _decoder(path)
        except (OSError, ValueError, ImportError) as exc:
            self.report({"ERROR"}, "libsac: cannot open %s: %s" % (path, exc))
            return {"CANCELLED"}
        dec = entry["decoder"]
        faces = dec.faces
        dec.seek(0)
        first = _to_blender(dec.next_frame(entry["buf"]), self.up)
        name = os.path.splitext(os.path.basename(path))[0]
        mesh = bpy.data.meshes.new(name)
        mesh.from_pydata(first.tolist(), [], faces.tolist())
        mesh.update()
        obj = bpy.data.objects.new(name, mesh)
        context.collection.objects.link(obj)
        obj["sac_path"], obj["sac_frame_start"], obj["sac_up"] = path, int(self.frame_start), self.up
        obj["_sac_shown"], obj["_sac_mesh"] = 0, mesh.name
        for o in context.view_layer.objects:
            o.select_set(False)
        obj.select_set(True)
        context.view_layer.objects.active = obj
        if self.set_frame_range:
            context.scene.frame_start = self.frame_start
            context.scene.frame_end = self.frame_start + dec.nframes - 1
        show_frame(obj, context.scene.frame_current)
        self.report({"INFO"}, "libsac: %s: %d frames x %d vertices" % (name, dec.nframes, dec.nverts))
        return {"FINISHED"}


# ----------------------------------------------------------------------------- export

def _polygons(mesh):
    np = _np()
    counts = np.empty(len(mesh.polygons), dtype=np.int64)
    mesh.polygons.foreach_get("loop_total", counts)
    flat = np.empty(len(mesh.loops), dtype=np.int64)
    mesh.loops.foreach_get("vertex_index", flat)
    return counts, flat


def evaluated_frames(context, obj, frames, progress=None):
    """(faces (m, 3) int32, positions (t, n, 3) float32 in Blender's world axes) of obj's
    evaluated mesh at scene frames; ValueError naming the first frame whose topology differs
    from the first's."""
    np = _np()
    scene = context.scene
    out, first = None, None
    for k, f in enumerate(frames):
        scene.frame_set(int(f))
        ev = obj.evaluated_get(context.evaluated_depsgraph_get())
        mesh = ev.to_mesh()
        try:
            co = np.empty(len(mesh.vertices) * 3, dtype=np.float32)
            mesh.vertices.foreach_get("co", co)
            co = co.reshape(-1, 3).astype(np.float64)
            m = np.array(ev.matrix_world, dtype=np.float64)
            co = co @ m[:3, :3].T + m[:3, 3]
            polys = _polygons(mesh)
        finally:
            ev.to_mesh_clear()
        if first is None:
            first = polys
            out = np.empty((len(frames), len(co), 3), dtype=np.float32)
        elif len(co) != out.shape[1] or not (np.array_equal(polys[0], first[0]) and np.array_equal(polys[1], first[1])):
            raise ValueError("the mesh of %r changes topology at frame %d (%d vertices, %d faces there; %d and %d at "
                             "frame %d): a .sac clip needs the same mesh in every frame (apply or remove the "
                             "modifier that adds or removes geometry)"
                             % (obj.name, int(f), len(co), len(polys[0]), out.shape[1], len(first[0]), int(frames[0])))
        out[k] = co
        if progress:
            progress(k + 1)
    counts, flat = first
    if counts.size and counts.min() < 3:
        raise ValueError("the mesh of %r has a face with fewer than 3 vertices" % obj.name)
    starts = np.cumsum(counts) - counts
    ntri = counts - 2
    poly = np.repeat(np.arange(counts.size), ntri)
    j = np.arange(poly.size) - np.repeat(np.cumsum(ntri) - ntri, ntri) + 1
    s = starts[poly]
    faces = np.stack([flat[s], flat[s + j], flat[s + j + 1]], axis=1).astype(np.int32)
    return faces, out


class ExportSac(bpy.types.Operator, ExportHelper):
    """Compress the evaluated mesh of the active object over the scene's frame range into a .sac clip"""
    bl_idname = "export_scene.libsac"
    bl_label = "Export libsac"
    filename_ext = ".sac"
    filter_glob: StringProperty(default="*.sac", options={"HIDDEN"})
    target: EnumProperty(name="Quality", default="STED",
                         items=[("STED", "STED", "the spatio-temporal edge difference the clip may reach"),
                                ("KG", "KG error (%)", "the Karni-Gotsman error, in percent"),
                                ("BPVF", "bits per vertex per frame", "the rate"),
                                ("STEP", "grid step", "the grid step in mean edge lengths (no search)")])
    value: FloatProperty(name="Value", default=0.01, min=0.0, precision=4,
                         description="the quality target's value (predictive mode; paper mode uses bases and bits)")
    mode: EnumProperty(name="Mode", default="predictive",
                       items=[("predictive", "predictive", "every frame on one grid, predicted from its decoded "
                                                           "neighbourhood"),
                              ("paper", "paper", "the method of the paper (manifold harmonic bases)")])
    bases: IntProperty(name="Bases (paper)", default=100, min=1)
    bits: IntProperty(name="Bits (paper)", default=18, min=4, max=30)
    up: EnumProperty(name="Up axis of the clip", default="Y",
                     items=[("Y", "Y up", "write the clip Y-up, as glTF and Alembic are"),
                            ("Z", "Z up", "keep Blender's axes")])

    @classmethod
    def poll(cls, context):
        return context.active_object is not None

    def execute(self, context):
        obj = context.active_object
        if obj is None or obj.type not in {"MESH", "CURVE", "SURFACE", "META", "FONT"}:
            self.report({"ERROR"}, "libsac: the active object is not a mesh")
            return {"CANCELLED"}
        sac = _sac()
        scene = context.scene
        frames = list(range(scene.frame_start, scene.frame_end + 1))
        keep = scene.frame_current
        wm = context.window_manager
        wm.progress_begin(0, 2 * len(frames))
        try:
            faces, pos = evaluated_frames(context, obj, frames, wm.progress_update)
            pos = _from_blender(pos, self.up).astype("float32")
            options = {"mode": self.mode}
            if self.mode == "paper":   # at most n - 1 bases on an n-vertex mesh
                options.update(bases=min(self.bases, max(pos.shape[1] - 1, 1)), bits=self.bits)
            else:
                key = {"STED": "target_sted", "KG": "target_kg", "BPVF": "target_bpvf", "STEP": "step"}[self.target]
                options[key] = self.value
            n = len(frames)
            result = sac.encode_with_details(faces, pos, progress=lambda d, t: wm.progress_update(
                n + int(n * d / max(t, 1))), **options)
            path = os.path.abspath(bpy.path.abspath(self.filepath))
            from sac import io as sac_io
            sac_io._atomic_write(path, lambda fh: fh.write(result.data), True)
        except ValueError as exc:
            self.report({"ERROR"}, "libsac: %s" % exc)
            return {"CANCELLED"}
        finally:
            wm.progress_end()
            scene.frame_set(keep)
        info = sac.info(result.data)
        kg = float(sac.kg_error(pos, result.reconstruction))
        sted = float(sac.sted(faces, pos, result.reconstruction))
        scene["libsac_export"] = {"path": path, "frames": n, "vertices": int(pos.shape[1]), "bytes": len(result.data),
                                  "bpvf": float(info["bpvf"]), "kg": kg, "sted": sted}
        self.report({"INFO"}, "libsac: %s: %d frames x %d vertices, %d bytes (%.3f bpvf), KG %.4f %%, STED %.5f"
                    % (os.path.basename(path), n, pos.shape[1], len(result.data), info["bpvf"], kg, sted))
        return {"FINISHED"}


def _menu_import(self, context):
    self.layout.operator(ImportSac.bl_idname, text="libsac (.sac)")


def _menu_export(self, context):
    self.layout.operator(ExportSac.bl_idname, text="libsac (.sac)")


def register():
    bpy.utils.register_class(ImportSac)
    bpy.utils.register_class(ExportSac)
    bpy.types.TOPBAR_MT_file_import.append(_menu_import)
    bpy.types.TOPBAR_MT_file_export.append(_menu_export)
    if _on_frame_change not in bpy.app.handlers.frame_change_post:
        bpy.app.handlers.frame_change_post.append(_on_frame_change)
    if _on_load not in bpy.app.handlers.load_post:
        bpy.app.handlers.load_post.append(_on_load)


def unregister():
    for lst, fn in ((bpy.app.handlers.frame_change_post, _on_frame_change), (bpy.app.handlers.load_post, _on_load)):
        if fn in lst:
            lst.remove(fn)
    bpy.types.TOPBAR_MT_file_import.remove(_menu_import)
    bpy.types.TOPBAR_MT_file_export.remove(_menu_export)
    bpy.utils.unregister_class(ExportSac)
    bpy.utils.unregister_class(ImportSac)
    _on_load()
