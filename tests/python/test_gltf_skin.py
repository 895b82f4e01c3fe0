"""Skinned glTF baked on load (sac.formats.gltf): linear blend skinning with 4 and 8
influences, node animations with STEP, LINEAR (slerp) and CUBICSPLINE samplers, morph targets
and skin together, the animation chosen by name or index, the frame rate given.

The files are generated here (a skinned limb, a character-like rig with several joints per
vertex, morphs plus skin) and by Blender from an armature it builds; each is compared with
Blender's own glTF importer evaluating the same file (positions within 1e-5 of the extent).
Those comparisons run Blender (bpy) in a process of its own and skip, saying why, without it;
the checks against closed forms run everywhere pygltflib is installed."""
import json
import math
import pathlib
import struct

import numpy as np
import pytest

import sac
from sac.formats import _bpy

pytest.importorskip("pygltflib")
from sac.formats import gltf as G   # noqa: E402  (after the skip)

SCENES = pathlib.Path(__file__).resolve().with_name("test_blender_scenes.py")
needs_bpy = pytest.mark.skipif(_bpy.python() is None, reason=_bpy.why_not())


# ----------------------------------------------------------------------------- building files

def quat(axis, angle):
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis)
    return np.concatenate([axis * math.sin(angle / 2), [math.cos(angle / 2)]])


class Doc:
    """A glTF document being built: accessors over one binary buffer, written as .glb."""

    def __init__(self):
        self.blob, self.views, self.accessors = bytearray(), [], []
        self.doc = {"asset": {"version": "2.0", "generator": "libsac tests"}, "scene": 0,
                    "scenes": [{"nodes": []}], "nodes": [], "meshes": []}

    def add(self, arr, comp, kind, bounds=False):
        arr = np.ascontiguousarray(arr)
        self.blob.extend(b"\0" * (-len(self.blob) % 4))
        self.views.append({"buffer": 0, "byteOffset": len(self.blob), "byteLength": arr.nbytes})
        self.blob.extend(arr.tobytes())
        acc = {"bufferView": len(self.views) - 1, "componentType": comp, "count": len(arr), "type": kind}
        if bounds:
            flat = arr.reshape(len(arr), -1)
            acc["min"], acc["max"] = flat.min(0).tolist(), flat.max(0).tolist()
        self.accessors.append(acc)
        return len(self.accessors) - 1

    def f32(self, arr, kind, bounds=False):
        return self.add(np.asarray(arr, dtype="<f4"), 5126, kind, bounds)

    def node(self, **kw):
        self.doc["nodes"].append({k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in kw.items()})
        return len(self.doc["nodes"]) - 1

    def mesh(self, positions, faces, joints=None, weights=None, targets=()):
        attrs = {"POSITION": self.f32(positions, "VEC3", bounds=True)}
        if joints is not None:
            for s in range(joints.shape[1] // 4):
                attrs["JOINTS_%d" % s] = self.add(joints[:, 4 * s:4 * s + 4].astype("<u2"), 5123, "VEC4")
                attrs["WEIGHTS_%d" % s] = self.f32(weights[:, 4 * s:4 * s + 4], "VEC4")
        prim = {"attributes": attrs, "indices": self.add(np.asarray(faces, "<u4").reshape(-1), 5125, "SCALAR"),
                "mode": 4}
        if len(targets):
            prim["targets"] = [{"POSITION": self.f32(t, "VEC3", bounds=True)} for t in targets]
        self.doc["meshes"].append({"primitives": [prim]})
        if len(targets):
            self.doc["meshes"][-1]["weights"] = [0.0] * len(targets)
        return len(self.doc["meshes"]) - 1

    def skin(self, joints, inverse_bind):
        ibm = np.asarray(inverse_bind).transpose(0, 2, 1).reshape(len(joints), 16)   # column-major
        self.doc.setdefault("skins", []).append({"joints": list(joints), "inverseBindMatrices": self.f32(ibm, "MAT4")})
        return len(self.doc["skins"]) - 1

    def animation(self, name, channels):
        """channels: (node, path, interpolation, times, values (k, w) or (k, 3, w) for CUBICSPLINE)."""
        samplers, chans = [], []
        for node, path, interp, times, values in channels:
            i_in = self.f32(np.asarray(times, dtype=np.float64)[:, None], "SCALAR", bounds=True)
            i_out = self.f32(np.asarray(values, dtype=np.float64).reshape(-1, 1 if path == "weights" else
                                                                          (4 if path == "rotation" else 3)),
                             "SCALAR" if path == "weights" else ("VEC4" if path == "rotation" else "VEC3"))
            samplers.append({"input": i_in, "output": i_out, "interpolation": interp})
            chans.append({"sampler": len(samplers) - 1, "target": {"node": node, "path": path}})
        self.doc.setdefault("animations", []).append({"name": name, "samplers": samplers, "channels": chans})

    def save(self, path):
        doc = dict(self.doc, accessors=self.accessors, bufferViews=self.views,
                   buffers=[{"byteLength": len(self.blob)}])
        pathlib.Path(path).write_bytes(G._glb(json.dumps(doc).encode(), bytes(self.blob)))
        return path


def tube(rings, around, length, radius):
    """A capless tube along +Y from 0 to length: (positions (n, 3), triangles)."""
    pos, faces = [], []
    for r in range(rings):
        for k in range(around):
            a = 2 * math.pi * k / around
            pos.append((radius * math.cos(a), length * r / (rings - 1), radius * math.sin(a)))
    for r in range(rings - 1):
        for k in range(around):
            a, b = r * around + k, r * around + (k + 1) % around
            faces += [(a, b + around, b), (a, a + around, b + around)]
    return np.array(pos), np.array(faces)


def inverse_binds(doc, joints):
    """The inverse of each joint's rest world matrix, from the document's node transforms."""
    class N:
        pass
    nodes = []
    for nd in doc.doc["nodes"]:
        n = N()
        n.matrix, n.children = None, nd.get("children")
        n.translation, n.rotation, n.scale = nd.get("translation"), nd.get("rotation"), nd.get("scale")
        nodes.append(n)

    class D:
        pass
    d = D()
    d.nodes = nodes
    world = G._node_matrices(d)
    return np.array([np.linalg.inv(world[j]) for j in joints])


def limb_file(path, rot_times, rot_interp, root_interp="STEP", rot_values=None):
    """A skinned limb: a tube along +Y on a chain of 3 joints (y = 0, 1, 2), each vertex on the
    two joints around it (4 influences, 2 used); the root translates (3 keys, root_interp) and
    scales (LINEAR), the other two rotate (keys at rot_times, rot_interp)."""
    pos, faces = tube(9, 8, 3.0, 0.25)
    d = Doc()
    j2 = d.node(name="j2", translation=[0.0, 1.0, 0.0])
    j1 = d.node(name="j1", translation=[0.0, 1.0, 0.0], children=[j2])
    j0 = d.node(name="j0", translation=[0.0, 0.0, 0.0], children=[j1])
    y = pos[:, 1]
    lo = np.clip(np.floor(y), 0, 1).astype(int)
    w_hi = np.clip(y - lo, 0, 1) * (y < 2) + (y >= 2)
    joints = np.zeros((len(pos), 4), int)
    weights = np.zeros((len(pos), 4))
    joints[:, 0], joints[:, 1] = lo, np.minimum(lo + 1, 2)
    weights[:, 0], weights[:, 1] = 1 - w_hi, w_hi
    sk = d.skin([j0, j1, j2], inverse_binds(d, [j0, j1, j2]))
    m = d.mesh(pos, faces, joints, weights)
    body = d.node(name="limb", mesh=m, skin=sk)
    d.doc["scenes"][0]["nodes"] = [j0, body]
    rot_times = np.asarray(rot_times, dtype=np.float64)
    u = rot_times / rot_times[-1]
    if rot_values is None:
        rot_values = [np.array([quat([0, 0, 1], 1.2 * x) for x in u]),
                      np.array([quat([1, 0, 1], -0.8 * x * x) for x in u])]
    three = np.array([0.0, 0.4, 1.0])
    chans = [(j0, "translation", root_interp, three, np.array([[0, 0, 0], [0.3, 0, 0], [0.3, 0.2, -0.1]])),
             (j0, "scale", "LINEAR", three[[0, 2]], np.array([[1, 1, 1], [1.2, 0.9, 1.0]])),
             (j1, "rotation", rot_interp, rot_times, rot_values[0]),
             (j2, "rotation", rot_interp, rot_times, rot_values[1])]
    chans = [c if c[2] != "CUBICSPLINE" else     # in-tangents 0.2, out-tangents -0.1
             (c[0], c[1], c[2], c[3], np.stack([np.zeros_like(c[4]) + 0.2, c[4], np.zeros_like(c[4]) - 0.1], 1))
             for c in chans]
    d.animation("bend", chans)
    return d.save(path), pos, faces


# ----------------------------------------------------------------------------- Blender's evaluation

def blender_frames(tmp_path, path, times, fps, node=None):
    params = {"path": str(path), "times": [float(t) for t in times], "fps": fps, "node": node,
              "out": str(tmp_path / "blender.npz")}
    (tmp_path / "gltf_eval.json").write_text(json.dumps(params))
    _bpy.run_script("Blender's glTF importer", SCENES, ["gltf_eval", tmp_path / "gltf_eval.json"])
    with np.load(params["out"]) as z:
        return z["frames"], z["faces"]


def assert_close_to_blender(ours, theirs, tol=1e-5):
    assert ours.shape == theirs.shape, (ours.shape, theirs.shape)
    extent = np.ptp(theirs.reshape(-1, 3), axis=0).max()
    err = np.abs(ours - theirs).max()
    assert err <= tol * extent, "max |ours - Blender's| = %.3g, %.3g of the extent %.3g" % (err, err / extent, extent)


def rig_file(path, interp="CUBICSPLINE"):
    """A character-like rig: hips, spine, head, two arms, hands and legs (9 joints, branching) under a
    body tube whose every vertex has 8 influences (JOINTS_0/1, WEIGHTS_0/1) from its distance to
    the joints; keys at 0, 0.25, .., 1 s: the spine and arms rotate (interp), the hips move
    (LINEAR), the head scales (STEP). The rest pose is the pose at time 0."""
    pos, faces = tube(13, 10, 3.0, 0.6)
    pos[:, 1] -= 1.0
    d = Doc()
    rest = {"head": [0, 1.0, 0], "armL": [0.6, 0.6, 0], "armR": [-0.6, 0.6, 0], "spine": [0, 0.5, 0],
            "legL": [0.3, -0.2, 0], "legR": [-0.3, -0.2, 0], "hips": [0, 0.3, 0]}
    ids = {"handL": d.node(name="handL", translation=[0.5, -0.2, 0]),
           "handR": d.node(name="handR", translation=[-0.5, -0.2, 0])}
    ids["head"] = d.node(name="head", translation=rest["head"])
    for name in ("armL", "armR"):
        ids[name] = d.node(name=name, translation=rest[name], children=[ids["hand" + name[-1]]])
    ids["spine"] = d.node(name="spine", translation=rest["spine"], children=[ids["head"], ids["armL"], ids["armR"]])
    for name in ("legL", "legR"):
        ids[name] = d.node(name=name, translation=rest[name])
    ids["hips"] = d.node(name="hips", translation=rest["hips"], children=[ids["spine"], ids["legL"], ids["legR"]])
    order = ["hips", "spine", "head", "armL", "armR", "legL", "legR", "handL", "handR"]
    joints_n = [ids[k] for k in order]
    world = G._node_matrices(type("D", (), {"nodes": [type("N", (), dict(matrix=None, children=nd.get("children"),
                                  translation=nd.get("translation"), rotation=None, scale=None))
                                  for nd in d.doc["nodes"]]}))
    centres = np.array([world[j][:3, 3] for j in joints_n])
    dist = np.linalg.norm(pos[:, None] - centres[None], axis=2)
    w = np.exp(-dist ** 2 / 0.5)
    top = np.argsort(-w, axis=1)[:, :8]
    weights = np.take_along_axis(w, top, 1)
    weights /= weights.sum(1, keepdims=True)
    sk = d.skin(joints_n, inverse_binds(d, joints_n))
    m = d.mesh(pos, faces, top, weights)
    body = d.node(name="body", mesh=m, skin=sk)
    d.doc["scenes"][0]["nodes"] = [ids["hips"], body]
    times = np.linspace(0, 1, 5)
    u = times
    rot = lambda axis, amp: np.array([quat(axis, amp * math.sin(2 * x)) for x in u])
    chans = [(ids["spine"], "rotation", interp, times, rot([0, 1, 0], 0.7)),
             (ids["armL"], "rotation", interp, times, rot([0, 0, 1], 1.0)),
             (ids["armR"], "rotation", interp, times, rot([1, 0, 0], -0.9)),
             (ids["hips"], "translation", "LINEAR", times, np.array(rest["hips"]) + np.outer(u, [0.2, 0.1, -0.3])),
             (ids["head"], "scale", "STEP", times, 1 + np.outer(u, [0.3, -0.2, 0.1])),
             (ids["handL"], "rotation", interp, times, rot([1, 1, 0], 1.1))]
    chans = [c if c[2] != "CUBICSPLINE" else
             (c[0], c[1], c[2], c[3], np.stack([np.full_like(c[4], 0.1), c[4], np.full_like(c[4], -0.2)], 1))
             for c in chans]
    d.animation("dance", chans)
    return d.save(path), pos, faces


def morph_skin_file(path):
    """The limb with two morph targets (a bulge and a twist of the tip) whose weights animate
    (LINEAR, 3 keys) under the skin's rotations (LINEAR, keyed every 0.1 s)."""
    times = np.round(np.arange(11) / 10.0, 6)
    pth, pos, faces = limb_file(path, times, "LINEAR")
    raw = pathlib.Path(pth).read_bytes()
    jlen = struct.unpack("<I", raw[12:16])[0]
    js = json.loads(raw[20:20 + jlen])
    blob = bytearray(raw[20 + jlen + 8:])
    d = Doc()
    d.doc, d.accessors, d.views, d.blob = ({k: v for k, v in js.items() if k not in ("accessors", "bufferViews", "buffers")},
                                          js["accessors"], js["bufferViews"], blob)
    r = np.linalg.norm(pos[:, [0, 2]], axis=1, keepdims=True)
    bulge = np.where(np.abs(pos[:, 1:2] - 1.0) < 0.6, 0.3 * pos * [1, 0, 1] / r, 0.0)
    twist = np.where(pos[:, 1:2] > 2.2, np.stack([-pos[:, 2], 0 * pos[:, 1], pos[:, 0]], 1) * 0.4, 0.0)
    prim = d.doc["meshes"][0]["primitives"][0]
    prim["targets"] = [{"POSITION": d.f32(bulge, "VEC3", bounds=True)}, {"POSITION": d.f32(twist, "VEC3", bounds=True)}]
    d.doc["meshes"][0]["weights"] = [0.0, 0.0]
    body = [i for i, nd in enumerate(d.doc["nodes"]) if "mesh" in nd][0]
    kt = d.f32(np.array([0.0, 0.5, 1.0])[:, None], "SCALAR", bounds=True)
    kv = d.f32(np.array([0, 0, 1, 0.2, 0.3, 1.0])[:, None], "SCALAR")
    an = d.doc["animations"][0]
    an["samplers"].append({"input": kt, "output": kv, "interpolation": "LINEAR"})
    an["channels"].append({"sampler": len(an["samplers"]) - 1, "target": {"node": body, "path": "weights"}})
    return d.save(path), pos, faces


def one_joint_file(path, channels, pos=None):
    """A small fan of triangles around (1, 0, 0), all weight on one joint at the origin whose
    channels are (path, interpolation, times, values)."""
    if pos is None:
        pos = np.array([[1, 0, 0], [1, 0.1, 0], [1, 0, 0.1], [1.1, 0, 0]], dtype=np.float64)
    d = Doc()
    j = d.node(name="joint")
    sk = d.skin([j], inverse_binds(d, [j]))
    jn, wt = np.zeros((len(pos), 4), int), np.zeros((len(pos), 4))
    wt[:, 0] = 1.0
    m = d.mesh(pos, [[0, 1, 2], [0, 2, 3]], jn, wt)
    d.doc["scenes"][0]["nodes"] = [j, d.node(name="fan", mesh=m, skin=sk)]
    d.animation("move", [(j,) + c for c in channels])
    return d.save(path), pos


def nlerp(q0, q1, s):
    q = q0 * (1 - s) + q1 * s
    return q / np.linalg.norm(q)


# ----------------------------------------------------------------------------- closed forms

def test_linear_rotation_is_slerp(tmp_path):
    """A quarter turn about Z over 1 s, sampled at 4 fps: 22.5 degrees a frame exactly (slerp),
    where interpolating the components (as Blender's importer does) gives other angles."""
    path, pos = one_joint_file(tmp_path / "turn.glb", [("rotation", "LINEAR", [0.0, 1.0],
                                                        np.array([quat([0, 0, 1], 0), quat([0, 0, 1], math.pi / 2)]))])
    faces, frames = sac.load(path, fps=4)
    assert frames.shape == (5, 4, 3)
    for k in range(5):
        a = k * math.pi / 8
        assert np.allclose(frames[k, 0], [math.cos(a), math.sin(a), 0], atol=1e-6)
    q = nlerp(quat([0, 0, 1], 0), quat([0, 0, 1], math.pi / 2), 0.25)
    assert abs(2 * math.atan2(q[2], q[3]) - math.pi / 8) > 1e-3     # the test tells slerp from nlerp


def test_cubicspline_is_the_hermite_spline_of_the_tangents(tmp_path):
    """Translation keys 0 -> (1, 0, 0) with out-tangent (2, 0, 0) at the first and in-tangent 0 at
    the second: x(s) = 2 (s^3 - 2 s^2 + s) + (3 s^2 - 2 s^3) over 1 s."""
    vals = np.array([[[0, 0, 0], [0, 0, 0], [2, 0, 0]], [[0, 0, 0], [1, 0, 0], [0, 0, 0]]], dtype=np.float64)
    path, pos = one_joint_file(tmp_path / "cubic.glb", [("translation", "CUBICSPLINE", [0.0, 1.0], vals)])
    _, frames = sac.load(path, fps=8)
    s = np.arange(9) / 8.0
    x = 2 * (s ** 3 - 2 * s ** 2 + s) + (3 * s ** 2 - 2 * s ** 3)
    assert np.allclose(frames[:, :, 0] - pos[None, :, 0], x[:, None], atol=1e-6)
    assert np.allclose(frames[:, :, 1:], pos[None, :, 1:], atol=1e-6)


def test_step_holds_and_the_ends_clamp(tmp_path):
    path, pos = one_joint_file(tmp_path / "step.glb", [("translation", "STEP", [0.25, 0.75],
                                                        np.array([[0, 1, 0], [0, 0, 2]], dtype=np.float64))])
    _, frames = sac.load(path, fps=4)
    assert frames.shape[0] == 4                      # times 0, 0.25, 0.5, 0.75: up to the last key
    shift = frames[:, 0] - pos[0]
    assert np.allclose(shift, [[0, 1, 0], [0, 1, 0], [0, 1, 0], [0, 0, 2]], atol=1e-6)


def test_rest_pose_is_the_mesh_and_8_influences_are_read(tmp_path):
    path, pos, faces = rig_file(tmp_path / "rig.glb")
    d = G.read(str(path), fps=4)
    assert np.array_equal(d["faces"], faces) and d["frames"].shape == (5, len(pos), 3)
    assert np.allclose(d["frames"][0], pos, atol=1e-5)          # joint world @ inverse bind = identity
    assert np.abs(d["frames"][2] - pos).max() > 0.1
    # the second set of influences counts: dropping JOINTS_1/WEIGHTS_1 changes the result
    raw = path.read_bytes()
    jlen = struct.unpack("<I", raw[12:16])[0]
    js = json.loads(raw[20:20 + jlen])
    attrs = js["meshes"][0]["primitives"][0]["attributes"]
    del attrs["JOINTS_1"], attrs["WEIGHTS_1"]
    four = tmp_path / "four.glb"
    four.write_bytes(G._glb(json.dumps(js).encode(), raw[20 + jlen + 8:]))
    assert np.abs(G.read(str(four), fps=4)["frames"][2] - d["frames"][2]).max() > 1e-3
    del attrs["WEIGHTS_0"]
    four.write_bytes(G._glb(json.dumps(js).encode(), raw[20 + jlen + 8:]))
    with pytest.raises(ValueError, match="JOINTS_0 without WEIGHTS_0"):
        sac.load(four)


def test_animation_by_name_or_index_and_the_frame_rate(tmp_path):
    path, pos = one_joint_file(tmp_path / "two.glb", [("translation", "LINEAR", [0.0, 2.0],
                                                       np.array([[0, 0, 0], [2, 0, 0]], dtype=np.float64))])
    raw = path.read_bytes()
    jlen = struct.unpack("<I", raw[12:16])[0]
    js = json.loads(raw[20:20 + jlen])
    second = json.loads(json.dumps(js["animations"][0]))
    second["name"] = "up"
    second["channels"][0]["target"]["path"] = "scale"
    js["animations"].append(second)
    path.write_bytes(G._glb(json.dumps(js).encode(), raw[20 + jlen + 8:]))
    with pytest.raises(ValueError, match="2 animations.*'move'.*'up'.*pass animation="):
        sac.load(path)
    _, by_name = sac.load(path, animation="move")
    _, by_index = sac.load(path, animation=0)
    assert np.array_equal(by_name, by_index) and by_name.shape[0] == 61    # 2 s at the default 30 fps
    assert np.allclose(by_name[30, 0], pos[0] + [1, 0, 0], atol=1e-6)
    _, scaled = sac.load(path, animation="up", fps=5)
    # the second animation keys the scale (0, 0, 0) -> (2, 0, 0) over 2 s: vertex 0 = (1, 0, 0) at 1 s
    assert scaled.shape[0] == 11 and np.allclose(scaled[5, 0], [1, 0, 0], atol=1e-6)
    assert np.allclose(scaled[5, 3], [1.1, 0, 0], atol=1e-6) and np.allclose(scaled[5, 1], [1, 0, 0], atol=1e-6)
    with pytest.raises(ValueError, match="no animation named 'walk'"):
        sac.load(path, animation="walk")
    with pytest.raises(ValueError, match="fps"):
        sac.load(path, fps=0)


def test_bad_skins_are_named(tmp_path):
    path, pos = one_joint_file(tmp_path / "bad.glb", [("translation", "LINEAR", [0.0, 1.0],
                                                       np.array([[0, 0, 0], [1, 0, 0]], dtype=np.float64))])
    raw = path.read_bytes()
    jlen = struct.unpack("<I", raw[12:16])[0]
    js = json.loads(raw[20:20 + jlen])
    js["skins"][0]["joints"] = [7]
    path.write_bytes(G._glb(json.dumps(js).encode(), raw[20 + jlen + 8:]))
    with pytest.raises(ValueError, match="skin 0 has no joints or a joint that is not a node"):
        sac.load(path)


# ----------------------------------------------------------------------------- against Blender

@needs_bpy
def test_skinned_limb_matches_blenders_importer(tmp_path):
    """Rotations keyed at every frame (10 fps), the root's translation STEP and LINEAR between
    its keys, its scale LINEAR: every frame matches Blender's evaluation."""
    path, _, _ = limb_file(tmp_path / "limb.glb", np.arange(11) / 10.0, "LINEAR", "STEP")
    ours = sac.load(path, fps=10)[1]
    theirs, _ = blender_frames(tmp_path, path, np.arange(11) / 10.0, 10)
    assert_close_to_blender(ours, theirs)
    path, _, _ = limb_file(tmp_path / "limb2.glb", np.arange(11) / 10.0, "STEP", "LINEAR")
    assert_close_to_blender(sac.load(path, fps=10)[1], blender_frames(tmp_path, path, np.arange(11) / 10.0, 10)[0])


@needs_bpy
def test_character_rig_matches_blenders_importer_at_its_keys(tmp_path):
    """9 joints, 8 influences a vertex, CUBICSPLINE rotations: at the keys (4 fps) ours and
    Blender's agree. Between keys they differ by design: Blender's importer drops CUBICSPLINE
    tangents (automatic Bezier handles) and interpolates quaternion components linearly,
    where glTF asks for the tangents' Hermite spline and slerp (the closed-form tests above)."""
    path, pos, _ = rig_file(tmp_path / "rig.glb")
    ours = sac.load(path, fps=4)[1]
    theirs, _ = blender_frames(tmp_path, path, np.arange(5) / 4.0, 4)
    assert_close_to_blender(ours, theirs)
    assert np.abs(ours[2] - pos).max() > 0.1


@needs_bpy
def test_morphs_and_skin_match_blenders_importer(tmp_path):
    path, pos, _ = morph_skin_file(tmp_path / "morph_skin.glb")
    ours = sac.load(path, fps=10)[1]
    theirs, _ = blender_frames(tmp_path, path, np.arange(11) / 10.0, 10)
    assert_close_to_blender(ours, theirs)
    # the morphs count: the same file without its weights channel differs
    raw = path.read_bytes()
    jlen = struct.unpack("<I", raw[12:16])[0]
    js = json.loads(raw[20:20 + jlen])
    js["animations"][0]["channels"].pop()
    plain = tmp_path / "plain.glb"
    plain.write_bytes(G._glb(json.dumps(js).encode(), raw[20 + jlen + 8:]))
    assert np.abs(sac.load(plain, fps=10)[1] - ours).max() > 0.05


@needs_bpy
def test_a_character_blender_exported(tmp_path):
    """Blender builds an armature, a body weighted to it and a shape key, and exports glTF: the
    baked frames match Blender's importer on that file and Blender's evaluation of the scene it
    came from, and encode and decode through sac.load."""
    glb = tmp_path / "character.glb"
    params = {"glb": str(glb), "out": str(tmp_path / "scene.npz")}
    (tmp_path / "character.json").write_text(json.dumps(params))
    _bpy.run_script("the character scene", SCENES, ["character", tmp_path / "character.json"])
    with np.load(params["out"]) as z:
        scene_frames, rest = z["frames"], z["rest"]
    d = G.read(str(glb), fps=24)
    faces, ours = d["faces"], d["frames"]
    theirs, _ = blender_frames(tmp_path, glb, d["times"], 24)
    assert_close_to_blender(ours, theirs)
    # the file's vertices are the scene's (the exporter may split some): match them at rest
    g = G._pygltflib().GLTF2().load(str(glb))
    base = G._Reader(g, str(glb)).accessor(g.meshes[0].primitives[0].attributes.POSITION)
    near = np.argmin(np.linalg.norm(base[:, None] - rest[None], axis=2), axis=1)
    assert np.abs(rest[near] - base).max() < 1e-5
    # the exporter keys scene frame f at f / 24 s (f = 1..12): our frame k is the scene's frame k,
    # and frame 0 (before the first key) holds frame 1
    assert len(ours) == len(scene_frames) + 1 == 13
    # (the export itself moves vertices by up to about 2e-5 of the extent: float32 keys and weights)
    assert_close_to_blender(ours[1:], scene_frames[:, near], tol=1e-4)
    assert np.array_equal(ours[0], ours[1])
    assert np.abs(ours[-1] - ours[0]).max() > 0.3
    faces2, frames2 = sac.load(glb)                 # the default: 30 fps
    assert len(frames2) == 16 and np.array_equal(faces2, faces)     # 0 .. 0.5 s
    data = sac.encode(faces, ours, target_sted=0.02)
    f3, decoded = sac.decode(data)
    assert decoded.shape == ours.shape and np.array_equal(f3, faces)
    assert sac.sted(faces, ours, decoded) <= 0.02 * 1.05
