"""glTF 2.0 morph-target animations (.glb binary, .gltf JSON), read and written with pygltflib.

Written: one mesh, one triangle primitive whose POSITION is frame 0, and frames 1 .. t-1 as
its morph targets (target k-1 holds frame k minus frame 0; their names in the mesh's
``extras.targetNames``), on one node; one animation with one channel, the node's
``weights``, keyed at frame i / fps seconds with weight 1 on frame i's target and 0 on the
others, ``STEP`` interpolation (``LINEAR`` blends between neighbouring frames in players).
Blender, three.js, Babylon.js and game engines import such a file as a shape-key / morph
animation. A .gltf file embeds its buffer as a base64 data URI (one self-contained file).

Read: any glTF 2.0 file with an animated triangle mesh, baked to positions: morph targets
(a node-level weights animation, e.g. a Blender export of shape keys), skins (linear blend
skinning with up to 8 influences, JOINTS_0/1 and WEIGHTS_0/1, and the skin's inverse bind
matrices), and node animations (translation, rotation, scale) of the mesh's node, its
ancestors or its skin's joints, with STEP, LINEAR (rotations: slerp) and CUBICSPLINE
samplers; morph targets and skinning together. Skinned and node animations are sampled at
the ``fps`` the caller gives (default 30) from time 0 to the last key; a morph-weight
animation alone, without ``fps``, gives one frame per key (CUBICSPLINE keys: their values),
which is what ``save`` writes. Without an animation the file gives one frame. Triangle
primitives are joined into one mesh (primitives sharing a POSITION accessor share vertices).
Not supported: primitives other than triangles (ValueError).
"""
import base64
import json
import os
import struct

import numpy as np

from . import _common

_COMPONENT = {5120: np.int8, 5121: np.uint8, 5122: np.int16, 5123: np.uint16, 5125: np.uint32,
              5126: np.float32}
_NORMALIZE = {5120: 127.0, 5121: 255.0, 5122: 32767.0, 5123: 65535.0}
_WIDTH = {"SCALAR": 1, "VEC2": 2, "VEC3": 3, "VEC4": 4, "MAT2": 4, "MAT3": 9, "MAT4": 16}
FLOAT, UNSIGNED_INT = 5126, 5125
ARRAY_BUFFER, ELEMENT_ARRAY_BUFFER = 34962, 34963
TRIANGLES = 4


def _pygltflib():
    try:
        import pygltflib
    except ImportError as exc:
        raise ImportError("glTF files need pygltflib: pip install pygltflib "
                          "(or pip install sac[formats])") from exc
    return pygltflib


# ----------------------------------------------------------------------------- reading

class _Reader:
    """Accessor decoding over a parsed pygltflib.GLTF2 (buffers fetched once each)."""

    def __init__(self, gltf, path):
        self.gltf, self.path, self._buffers = gltf, path, {}

    def buffer(self, i):
        if i not in self._buffers:
            b = self.gltf.buffers[i]
            if b.uri is None:
                data = self.gltf.binary_blob()
            elif b.uri.startswith("data:"):
                data = base64.b64decode(b.uri.split(",", 1)[1])
            else:
                from urllib.parse import unquote
                data = _common.read_exactly(os.path.join(os.path.dirname(self.path), unquote(b.uri)))
            if data is None or len(data) < (b.byteLength or 0):
                raise ValueError("%s: buffer %d is missing or shorter than its byteLength"
                                 % (self.path, i))
            self._buffers[i] = bytes(data)
        return self._buffers[i]

    def accessor(self, index):
        """Accessor index as float64 (count, width); normalized integers scaled, sparse
        substitution applied."""
        if index is None or not 0 <= index < len(self.gltf.accessors):
            raise ValueError("%s: accessor %r does not exist" % (self.path, index))
        a = self.gltf.accessors[index]
        if a.componentType not in _COMPONENT or a.type not in _WIDTH:
            raise ValueError("%s: accessor %d has componentType %r, type %r"
                             % (self.path, index, a.componentType, a.type))
        dt = np.dtype(_COMPONENT[a.componentType]).newbyteorder("<")
        k, count = _WIDTH[a.type], a.count
        out = self._view(a.bufferView, a.byteOffset or 0, dt, count, k, index)
        if a.sparse is not None and a.sparse.count:
            s = a.sparse
            idt = np.dtype(_COMPONENT[s.indices.componentType]).newbyteorder("<")
            idx = self._view(s.indices.bufferView, s.indices.byteOffset or 0, idt, s.count, 1,
                             index, tight=True)[:, 0].astype(np.int64)
            vals = self._view(s.values.bufferView, s.values.byteOffset or 0, dt, s.count, k, index,
                              tight=True)
            if idx.size and (idx.min() < 0 or idx.max() >= count):
                raise ValueError("%s: accessor %d: sparse index out of range" % (self.path, index))
            out[idx] = vals
        if a.normalized and a.componentType in _NORMALIZE:
            out = np.maximum(out / _NORMALIZE[a.componentType], -1.0)
        return out

    def _view(self, view, offset, dt, count, k, index, tight=False):
        if view is None:
            return np.zeros((count, k))
        bv = self.gltf.bufferViews[view]
        data = self.buffer(bv.buffer)
        start = (bv.byteOffset or 0) + offset
        stride = (None if tight else bv.byteStride) or dt.itemsize * k
        end = start + stride * (count - 1) + dt.itemsize * k if count else start
        if end > (bv.byteOffset or 0) + bv.byteLength or end > len(data):
            raise ValueError("%s: accessor %d reads past its buffer view" % (self.path, index))
        arr = np.ndarray((count, k), dt, data, start, (stride, dt.itemsize))
        return arr.astype(np.float64)


def _target_position(target):
    # pygltflib parses a morph target as a dict, or as Attributes when built in memory.
    pos = target.get("POSITION") if isinstance(target, dict) else getattr(target, "POSITION", None)
    return pos if isinstance(pos, int) else None


def _attribute(attrs, name):
    # Attributes of a primitive: pygltflib's Attributes (JOINTS_1 and WEIGHTS_1 may arrive as
    # extra attributes) or a dict.
    if isinstance(attrs, dict):
        v = attrs.get(name)
    else:
        v = getattr(attrs, name, None)
    return v if isinstance(v, int) else None


# ----------------------------------------------------------------------------- transforms

_TRS = ("translation", "rotation", "scale")


def _quat_matrix(q):
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4) stored (x, y, z, w)."""
    x, y, z, w = np.moveaxis(np.asarray(q, dtype=np.float64), -1, 0)
    return np.stack([np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
                     np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
                     np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1)], -2)


def _trs_matrices(t, r, s):
    """4x4 matrices (..., 4, 4) of translation (..., 3), rotation (..., 4), scale (..., 3)."""
    m = np.zeros(np.shape(t)[:-1] + (4, 4))
    m[..., :3, :3] = _quat_matrix(r) * np.asarray(s)[..., None, :]
    m[..., :3, 3] = t
    m[..., 3, 3] = 1.0
    return m


def _rest_trs(nd):
    """(translation, rotation, scale, matrix or None) of a node as the file states it."""
    if nd.matrix is not None and len(nd.matrix) == 16:
        return None, None, None, np.array(nd.matrix, dtype=np.float64).reshape(4, 4).T   # column-major
    t = np.array(nd.translation if nd.translation is not None else (0.0, 0.0, 0.0), dtype=np.float64)
    r = np.array(nd.rotation if nd.rotation is not None else (0.0, 0.0, 0.0, 1.0), dtype=np.float64)
    s = np.array(nd.scale if nd.scale is not None else (1.0, 1.0, 1.0), dtype=np.float64)
    return t, r, s, None


def _parents(gltf, path):
    """parent[i] (-1 for roots) and an order in which every parent comes before its children."""
    n = len(gltf.nodes)
    parent = np.full(n, -1)
    for i, nd in enumerate(gltf.nodes):
        for c in nd.children or []:
            if not 0 <= c < n:
                raise ValueError("%s: node %d has child %r, which does not exist" % (path, i, c))
            if parent[c] >= 0 and parent[c] != i:
                raise ValueError("%s: node %d has two parents (%d and %d)" % (path, c, parent[c], i))
            parent[c] = i
    order, state = [], np.zeros(n, int)     # 0 new, 1 on the path, 2 done
    for i in range(n):
        chain, j = [], i
        while j >= 0 and state[j] == 0:
            state[j] = 1
            chain.append(j)
            j = parent[j]
        if j >= 0 and state[j] == 1:
            raise ValueError("glTF node hierarchy has a cycle at node %d" % j)
        for k in reversed(chain):
            state[k] = 2
            order.append(k)
    return parent, order


def _world_matrices(gltf, path, trs):
    """World matrices (f, nodes, 4, 4) of every node at f sampled times. trs: for each node
    (translation (f, 3), rotation (f, 4), scale (f, 3)), or a fixed matrix (4, 4)."""
    parent, order = _parents(gltf, path)
    f = next((len(x[0]) for x in trs if isinstance(x, tuple)), 1)
    local = np.empty((f, len(trs), 4, 4))
    for i, x in enumerate(trs):
        local[:, i] = _trs_matrices(*x) if isinstance(x, tuple) else x
    world = np.empty_like(local)
    for i in order:
        world[:, i] = local[:, i] if parent[i] < 0 else world[:, parent[i]] @ local[:, i]
    return world


def _node_matrices(gltf):
    """Static world matrix (4x4) of every node (the file's transforms, no animation)."""
    trs = []
    for nd in gltf.nodes:
        t, r, s, m = _rest_trs(nd)
        trs.append(m if m is not None else (t[None], r[None], s[None]))
    return list(_world_matrices(gltf, "glTF", trs)[0])


# ----------------------------------------------------------------------------- animation

def _slerp(q0, q1, s):
    """Shortest-path spherical interpolation of unit quaternions (k, 4) at fractions s (k,)."""
    q0 = q0 / np.linalg.norm(q0, axis=1, keepdims=True)
    q1 = q1 / np.linalg.norm(q1, axis=1, keepdims=True)
    d = np.sum(q0 * q1, axis=1)
    q1 = np.where(d[:, None] < 0, -q1, q1)
    d = np.abs(d)
    theta = np.arccos(np.clip(d, -1.0, 1.0))
    sin = np.sin(theta)
    near = sin < 1e-9
    safe = np.where(near, 1.0, sin)
    a = np.where(near, 1.0 - s, np.sin((1.0 - s) * theta) / safe)
    b = np.where(near, s, np.sin(s * theta) / safe)
    q = a[:, None] * q0 + b[:, None] * q1
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def _sample(keys, values, interpolation, times, rotation, where):
    """A sampler's output at times (f,): keys (k,) seconds, values (k, w) (CUBICSPLINE: (k, 3, w),
    in-tangent, value, out-tangent). Before the first key the first value, after the last the
    last; STEP holds a key's value until the next; LINEAR interpolates (rotations by slerp);
    CUBICSPLINE is the Hermite spline of the keys and tangents (rotations normalized)."""
    if len(keys) == 0:
        raise ValueError("%s: the sampler has no keys" % where)
    if np.any(np.diff(keys) <= 0):
        raise ValueError("%s: the sampler's key times do not increase" % where)
    cubic = interpolation == "CUBICSPLINE"
    v = values[:, 1] if cubic else values
    # Key times are float32 in files: a sample within float32 rounding of a key is at that key.
    eps = 4 * float(np.finfo(np.float32).eps) * max(1.0, float(np.abs(keys).max()))
    k = np.clip(np.searchsorted(keys, times + eps, side="right") - 1, 0, len(keys) - 1)
    k1 = np.minimum(k + 1, len(keys) - 1)
    dt = keys[k1] - keys[k]
    s = np.where(dt > 0, (times - keys[k]) / np.where(dt > 0, dt, 1.0), 0.0)
    s = np.clip(s, 0.0, 1.0)
    if interpolation == "STEP" or len(keys) == 1:
        out = v[k]
    elif interpolation == "LINEAR":
        out = _slerp(v[k], v[k1], s) if rotation else v[k] * (1 - s)[:, None] + v[k1] * s[:, None]
    elif cubic:
        s2, s3 = s * s, s * s * s
        h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
        out = (h00[:, None] * v[k] + (h10 * dt)[:, None] * values[k, 2]
               + h01[:, None] * v[k1] + (h11 * dt)[:, None] * values[k1, 0])
    else:
        raise ValueError("%s: unknown interpolation %r" % (where, interpolation))
    if rotation:
        out = out / np.linalg.norm(out, axis=1, keepdims=True)
    return out


def _channel_values(r, anim, ch, width, where):
    """(keys (k,), values (k, w) or (k, 3, w), interpolation) of an animation channel."""
    if ch.sampler is None or not 0 <= ch.sampler < len(anim.samplers):
        raise ValueError("%s: the channel's sampler %r does not exist" % (where, ch.sampler))
    sampler = anim.samplers[ch.sampler]
    interp = sampler.interpolation or "LINEAR"
    keys = r.accessor(sampler.input)[:, 0]
    out = r.accessor(sampler.output).reshape(-1)
    per = 3 if interp == "CUBICSPLINE" else 1
    if out.size != per * len(keys) * width:
        raise ValueError("%s: the %s output has %d values for %d keys x %d (expected %d)"
                         % (where, interp, out.size, len(keys), width, per * len(keys) * width))
    values = out.reshape(len(keys), 3, width) if per == 3 else out.reshape(len(keys), width)
    return keys, values, interp


def _name_or_index(items, key, what, path):
    if isinstance(key, (int, np.integer)) and not isinstance(key, bool):
        if not 0 <= key < len(items):
            raise ValueError("%s: no %s %d (the file has %d)" % (path, what, key, len(items)))
        return int(key)
    hits = [i for i, it in enumerate(items) if it.name == key]
    if not hits:
        raise ValueError("%s: no %s named %r (names: %s)" % (path, what, key,
                         ", ".join(repr(it.name) for it in items if it.name) or "none"))
    return hits[0]


def _depends(gltf, ni, parent):
    """The nodes whose transforms move node ni's vertices: its ancestors and itself, and, for
    a skinned node, its skin's joints and their ancestors (the node itself then does not)."""
    def up(i):
        out = set()
        while i >= 0 and i not in out:
            out.add(i)
            i = parent[i]
        return out
    nd = gltf.nodes[ni]
    if nd.skin is not None and 0 <= nd.skin < len(gltf.skins or []):
        deps = set()
        for j in gltf.skins[nd.skin].joints or []:
            deps |= up(j)
        return deps
    return up(ni)


def _affects(an, ni, deps):
    return any(c.target is not None and ((c.target.path == "weights" and c.target.node == ni)
                                         or (c.target.path in _TRS and c.target.node in deps))
               for c in an.channels or [])


def _pick(gltf, path, node, animation, parent):
    """(node index, animation index or None) of the animated mesh."""
    anims = gltf.animations or []
    chosen = None if animation is None else _name_or_index(anims, animation, "animation", path)
    pool = list(range(len(anims))) if chosen is None else [chosen]
    meshes = [i for i, nd in enumerate(gltf.nodes or []) if nd.mesh is not None]
    if node is not None:
        ni = _name_or_index(gltf.nodes or [], node, "node", path)
        if gltf.nodes[ni].mesh is None:
            raise ValueError("%s: node %r has no mesh" % (path, node))
    elif len(meshes) == 1:
        ni = meshes[0]
    else:
        moving = [m for m in meshes if any(_affects(anims[a], m, _depends(gltf, m, parent)) for a in pool)]
        if len(moving) != 1:
            raise ValueError("%s: %d mesh nodes, %d of them animated (%s): pass node= to choose"
                             % (path, len(meshes), len(moving), ", ".join(
                                 "%d %r" % (i, gltf.nodes[i].name) for i in (moving or meshes))))
        ni = moving[0]
    if chosen is not None:
        return ni, chosen
    deps = _depends(gltf, ni, parent)
    hits = [a for a in pool if _affects(anims[a], ni, deps)]
    if len(hits) > 1:
        raise ValueError("%s: node %d is animated by %d animations (%s): pass animation= to choose"
                         % (path, ni, len(hits), ", ".join("%d %r" % (a, anims[a].name) for a in hits)))
    return ni, (hits[0] if hits else None)


# ----------------------------------------------------------------------------- reading

def _geometry(r, gltf, path, nd):
    """The node's mesh: blocks {POSITION accessor: (base (n, 3), target accessors, offset,
    primitive)}, faces (m, 3) int64, the number of morph targets."""
    mesh = gltf.meshes[nd.mesh]
    blocks, faces = {}, []
    for p, prim in enumerate(mesh.primitives):
        mode = TRIANGLES if prim.mode is None else prim.mode
        if mode != TRIANGLES:
            raise ValueError("%s: mesh %d primitive %d has mode %d; only triangles (4) are "
                             "supported" % (path, nd.mesh, p, mode))
        pa = prim.attributes.POSITION
        if pa is None:
            raise ValueError("%s: mesh %d primitive %d has no POSITION" % (path, nd.mesh, p))
        if pa not in blocks:
            base = r.accessor(pa)
            if base.shape[1] != 3:
                raise ValueError("%s: POSITION accessor %d is not VEC3" % (path, pa))
            offset = sum(len(b[0]) for b in blocks.values())
            blocks[pa] = (base, [_target_position(t) for t in (prim.targets or [])], offset, prim)
        base, _, offset, _ = blocks[pa]
        if prim.indices is None:
            idx = np.arange(len(base), dtype=np.int64)
        else:
            idx = r.accessor(prim.indices)[:, 0].astype(np.int64)
        if len(idx) % 3:
            raise ValueError("%s: mesh %d primitive %d has %d indices, not a multiple of 3"
                             % (path, nd.mesh, p, len(idx)))
        if idx.size and (idx.min() < 0 or idx.max() >= len(base)):
            raise ValueError("%s: mesh %d primitive %d: index out of range" % (path, nd.mesh, p))
        faces.append(idx.reshape(-1, 3) + offset)
    ntargets = {len(b[1]) for b in blocks.values()}
    if len(ntargets) > 1:
        raise ValueError("%s: the primitives of mesh %d have different numbers of morph targets"
                         % (path, nd.mesh))
    faces = np.concatenate(faces) if faces else np.zeros((0, 3), np.int64)
    if not len(faces):
        raise ValueError("%s: mesh %d has no triangles" % (path, nd.mesh))
    return blocks, faces, ntargets.pop()


def _influences(r, path, prim, nverts, njoints, where):
    """(joints (n, k) int, weights (n, k), normalized per vertex) of a skinned primitive, from
    JOINTS_0/WEIGHTS_0 and, where present, JOINTS_1/WEIGHTS_1 (k = 4 or 8)."""
    js, ws = [], []
    for set_ in (0, 1):
        ja, wa = _attribute(prim.attributes, "JOINTS_%d" % set_), _attribute(prim.attributes, "WEIGHTS_%d" % set_)
        if ja is None and wa is None:
            continue
        if ja is None or wa is None:
            raise ValueError("%s: %s has %s without %s" % (path, where, *(("WEIGHTS_%d" % set_, "JOINTS_%d" % set_)
                             if ja is None else ("JOINTS_%d" % set_, "WEIGHTS_%d" % set_))))
        j, w = r.accessor(ja), r.accessor(wa)
        if j.shape != (nverts, 4) or w.shape != (nverts, 4):
            raise ValueError("%s: %s: JOINTS_%d / WEIGHTS_%d must be VEC4 with one per vertex (%d), got %s and %s"
                             % (path, where, set_, set_, nverts, j.shape, w.shape))
        js.append(j)
        ws.append(w)
    if not js:
        raise ValueError("%s: %s is skinned but has no JOINTS_0 / WEIGHTS_0" % (path, where))
    joints, weights = np.concatenate(js, axis=1).astype(np.int64), np.concatenate(ws, axis=1)
    used = weights != 0
    if np.any(used & ((joints < 0) | (joints >= njoints))):
        bad = int(joints[used & ((joints < 0) | (joints >= njoints))][0])
        raise ValueError("%s: %s: joint index %d out of range for a skin of %d joints" % (path, where, bad, njoints))
    if np.any(weights < 0) or not np.isfinite(weights).all():
        raise ValueError("%s: %s: negative or non-finite skin weights" % (path, where))
    total = weights.sum(axis=1, keepdims=True)
    weights = np.where(total > 0, weights / np.where(total > 0, total, 1.0), 0.0)
    return np.where(used, joints, 0), weights


def read(path, node=None, animation=None, fps=None):
    """Reads the animated mesh: a dict with ``faces``, ``frames``, ``times`` (seconds) and
    ``node`` (the node's index). ``node``, ``animation``: index or name, to choose; ``fps``:
    the rate the animation is sampled at (see ``load``)."""
    pg = _pygltflib()
    if fps is not None and not (isinstance(fps, (int, float, np.integer, np.floating))
                                and not isinstance(fps, bool) and fps > 0):
        raise ValueError("load: fps must be a positive number, got %r" % (fps,))
    try:
        gltf = pg.GLTF2().load(path)
    except (OSError, ValueError, KeyError, json.JSONDecodeError) as exc:
        raise ValueError("%s: cannot read as glTF: %s" % (path, exc)) from exc
    if gltf is None or not gltf.nodes or not gltf.meshes:
        raise ValueError("%s: the glTF file holds no mesh node" % path)
    r = _Reader(gltf, path)
    parent, _ = _parents(gltf, path)
    for k, skin in enumerate(gltf.skins or []):
        if not skin.joints or min(skin.joints) < 0 or max(skin.joints) >= len(gltf.nodes):
            raise ValueError("%s: skin %d has no joints or a joint that is not a node" % (path, k))
    ni, ai = _pick(gltf, path, node, animation, parent)
    nd = gltf.nodes[ni]
    if nd.mesh < 0 or nd.mesh >= len(gltf.meshes):
        raise ValueError("%s: node %d names mesh %r, which does not exist" % (path, ni, nd.mesh))
    blocks, faces, ntargets = _geometry(r, gltf, path, nd)
    anim = None if ai is None else gltf.animations[ai]
    where = "%s: animation %d" % (path, ai) if anim is not None else path

    # The channels: node TRS (any node) and the chosen node's morph weights.
    trs_channels, weight_channel = {}, None
    for c, ch in enumerate(anim.channels if anim is not None else []):
        tgt = ch.target
        if tgt is None or tgt.node is None:
            continue
        if not 0 <= tgt.node < len(gltf.nodes):
            raise ValueError("%s channel %d: node %r does not exist" % (where, c, tgt.node))
        if tgt.path in _TRS:
            if gltf.nodes[tgt.node].matrix is not None and len(gltf.nodes[tgt.node].matrix) == 16:
                raise ValueError("%s channel %d animates the %s of node %d, which has a matrix"
                                 % (where, c, tgt.path, tgt.node))
            trs_channels[(tgt.node, tgt.path)] = _channel_values(
                r, anim, ch, 4 if tgt.path == "rotation" else 3, "%s channel %d" % (where, c))
        elif tgt.path == "weights" and tgt.node == ni:
            weight_channel = _channel_values(r, anim, ch, ntargets, "%s channel %d" % (where, c))

    # The times: a morph-weight animation alone, without fps, gives its key times (one frame
    # per key); anything else is sampled at fps (default 30) from 0 to the last key.
    skinned = nd.skin is not None
    if anim is None:
        times = np.zeros(1)
    elif fps is None and not trs_channels and not skinned and weight_channel is not None:
        times = weight_channel[0]
    else:
        rate = 30.0 if fps is None else float(fps)
        ends = [k[-1] for k, _, _ in list(trs_channels.values()) + ([weight_channel] if weight_channel else []) if len(k)]
        end = max(ends) if ends else 0.0
        times = np.arange(int(np.floor(end * rate + 1e-4)) + 1) / rate
    f = len(times)

    # Morph weights per frame.
    default = list(getattr(nd, "weights", None) or gltf.meshes[nd.mesh].weights or [0.0] * ntargets)
    if len(default) != ntargets:
        raise ValueError("%s: node %d has %d default morph weights for %d targets" % (path, ni, len(default), ntargets))
    if weight_channel is not None:
        keys, values, interp = weight_channel
        weights = _sample(keys, values, interp, times, False, where + " weights")
    else:
        weights = np.tile(np.array(default, dtype=np.float64), (f, 1))

    # Node transforms per frame.
    trs = []
    for i, n_ in enumerate(gltf.nodes):
        t, q, s, m = _rest_trs(n_)
        if m is not None:
            trs.append(m)
            continue
        parts = []
        for name, rest in zip(_TRS, (t, q, s)):
            if (i, name) in trs_channels:
                keys, values, interp = trs_channels[(i, name)]
                parts.append(_sample(keys, values, interp, times, name == "rotation",
                                     "%s: node %d %s" % (where, i, name)))
            else:
                parts.append(np.tile(rest, (f, 1)))
        trs.append(tuple(parts))
    world = _world_matrices(gltf, path, trs)

    if skinned:
        if not 0 <= nd.skin < len(gltf.skins or []):
            raise ValueError("%s: node %d names skin %r, which does not exist" % (path, ni, nd.skin))
        skin = gltf.skins[nd.skin]
        joints = list(skin.joints)
        if skin.inverseBindMatrices is not None:
            ibm = r.accessor(skin.inverseBindMatrices)
            if ibm.shape != (len(joints), 16):
                raise ValueError("%s: skin %d: inverseBindMatrices must be %d MAT4s, got %s"
                                 % (path, nd.skin, len(joints), ibm.shape))
            ibm = ibm.reshape(-1, 4, 4).transpose(0, 2, 1)      # column-major
        else:
            ibm = np.tile(np.eye(4), (len(joints), 1, 1))
        joint_mats = world[:, joints] @ ibm                      # (f, joints, 4, 4)

    nverts = sum(len(b[0]) for b in blocks.values())
    frames = np.empty((f, nverts, 3), dtype=np.float32)
    targets = {}
    for pa, (base, tacc, offset, prim) in blocks.items():
        n = len(base)
        if skinned:
            jidx, jw = _influences(r, path, prim, n, len(joints), "mesh %d primitive with POSITION %d" % (nd.mesh, pa))
            weightless = jw.sum(axis=1) == 0
        for k in range(f):
            pos = base.copy()
            for j in np.flatnonzero(weights[k]):
                if tacc[j] is None:
                    continue
                if tacc[j] not in targets:
                    targets[tacc[j]] = r.accessor(tacc[j])
                    if targets[tacc[j]].shape != base.shape:
                        raise ValueError("%s: morph target accessor %d has %d values for %d vertices"
                                         % (path, tacc[j], len(targets[tacc[j]]), n))
                pos += weights[k, j] * targets[tacc[j]]
            if skinned:
                # linear blend skinning: sum over influences of w * (joint world @ inverse bind)
                blend = np.einsum("vi,virc->vrc", jw, joint_mats[k][jidx][:, :, :3, :])
                out = np.einsum("vrc,vc->vr", blend[:, :, :3], pos) + blend[:, :, 3]
                out[weightless] = pos[weightless]
            else:
                m = world[k, ni]
                out = pos @ m[:3, :3].T + m[:3, 3]
            frames[k, offset:offset + n] = out
    if not np.isfinite(frames).all():
        raise ValueError("%s: non-finite positions" % path)
    return {"faces": faces.astype(np.int32), "frames": frames, "times": times, "node": ni}


def load(path, node=None, animation=None, fps=None):
    """Reads a .glb / .gltf animation, baked to positions; returns ``(faces, frames)``.

    The mesh is placed as the file's scene places it: by its node's world transform, or,
    when skinned, by linear blend skinning (JOINTS_0/WEIGHTS_0 and JOINTS_1/WEIGHTS_1, up
    to 8 influences, weights normalized per vertex; each joint's world matrix times its
    inverse bind matrix; vertices without weight stay as they are), the morph targets
    applied first. Node animations (translation, rotation, scale; STEP, LINEAR with slerp
    for rotations, CUBICSPLINE) and morph-weight animations are evaluated.

    ``node``, ``animation``: index or name of the mesh node and the animation, needed only
    when the file has several animated ones. ``fps``: frames per second of the sampling, at
    times 0, 1/fps, ... up to the animation's last key (default 30); a morph-weight
    animation alone, without ``fps``, gives one frame per key instead (what ``save``
    writes)."""
    d = read(path, node=node, animation=animation, fps=fps)
    return d["faces"], d["frames"]


# ----------------------------------------------------------------------------- writing

def build(faces, frames, fps=24.0, interpolation="STEP", name="sac"):
    """The pygltflib.GLTF2 document and its binary buffer (bytes) for an animation."""
    pg = _pygltflib()
    t, n = frames.shape[:2]
    blob = bytearray()
    views, accessors = [], []

    def add(arr, comp, kind, target=None, bounds=False):
        arr = np.ascontiguousarray(arr)
        blob.extend(b"\0" * (-len(blob) % 4))
        views.append(pg.BufferView(buffer=0, byteOffset=len(blob), byteLength=arr.nbytes,
                                   target=target))
        blob.extend(arr.tobytes())
        flat = arr.reshape(len(arr), -1)
        acc = pg.Accessor(bufferView=len(views) - 1, componentType=comp, count=len(arr), type=kind)
        if bounds:
            acc.min = [float(v) for v in flat.min(axis=0)]
            acc.max = [float(v) for v in flat.max(axis=0)]
        accessors.append(acc)
        return len(accessors) - 1

    i_idx = add(faces.astype("<u4").reshape(-1), UNSIGNED_INT, "SCALAR", ELEMENT_ARRAY_BUFFER)
    base = frames[0].astype("<f4")
    i_pos = add(base, FLOAT, "VEC3", ARRAY_BUFFER, bounds=True)
    targets = [pg.Attributes(POSITION=add((frames[k] - frames[0]).astype("<f4"), FLOAT, "VEC3",
                                          ARRAY_BUFFER, bounds=True)) for k in range(1, t)]
    prim = pg.Primitive(attributes=pg.Attributes(POSITION=i_pos), indices=i_idx, mode=TRIANGLES,
                        targets=targets or None)
    mesh = pg.Mesh(name=name, primitives=[prim])
    animations = []
    if t > 1:
        mesh.weights = [0.0] * (t - 1)
        mesh.extras = {"targetNames": ["frame_%04d" % k for k in range(1, t)]}
        times = (np.arange(t, dtype=np.float64) / float(fps)).astype("<f4")
        weights = np.eye(t, dtype="<f4")[:, 1:]
        i_in = add(times, FLOAT, "SCALAR", bounds=True)
        i_out = add(weights.reshape(-1), FLOAT, "SCALAR")
        animations = [pg.Animation(
            name=name, samplers=[pg.AnimationSampler(input=i_in, output=i_out,
                                                     interpolation=interpolation)],
            channels=[pg.AnimationChannel(sampler=0, target=pg.AnimationChannelTarget(
                node=0, path="weights"))])]
    gltf = pg.GLTF2(asset=pg.Asset(version="2.0", generator="libsac (sac.formats.gltf)"),
                    scene=0, scenes=[pg.Scene(nodes=[0])], nodes=[pg.Node(mesh=0, name=name)],
                    meshes=[mesh], accessors=accessors, bufferViews=views,
                    buffers=[pg.Buffer(byteLength=len(blob))], animations=animations)
    return gltf, bytes(blob)


def _json_bytes(gltf):
    # glTF arrays, where present, must not be empty: drop those pygltflib leaves empty.
    doc = json.loads(gltf.gltf_to_json())

    def prune(x):
        if isinstance(x, dict):
            return {k: prune(v) for k, v in x.items() if v not in ([], {}, None)}
        if isinstance(x, list):
            return [prune(v) for v in x]
        return x
    return json.dumps(prune(doc), separators=(",", ":")).encode("utf-8")


def _glb(json_chunk, blob):
    json_chunk += b" " * (-len(json_chunk) % 4)
    blob += b"\0" * (-len(blob) % 4)
    total = 12 + 8 + len(json_chunk) + 8 + len(blob)
    return b"".join([b"glTF", struct.pack("<II", 2, total), struct.pack("<I", len(json_chunk)),
                     b"JSON", json_chunk, struct.pack("<I", len(blob)), b"BIN\0", blob])


def save(path, faces, frames, *, overwrite=False, fps=24.0, interpolation="STEP", name="sac"):
    """Writes a .glb (binary) or .gltf (JSON, buffer embedded) morph-target animation;
    returns ``[path]``.

    ``fps``: frame i is keyed at i / fps seconds. ``interpolation``: ``"STEP"`` (the frames
    exactly) or ``"LINEAR"`` (players blend neighbouring frames). ``name``: the node's,
    mesh's and animation's name."""
    if interpolation not in ("STEP", "LINEAR"):
        raise ValueError("save: interpolation must be 'STEP' or 'LINEAR', got %r" % (interpolation,))
    if not fps > 0:
        raise ValueError("save: fps must be positive, got %r" % (fps,))
    faces, frames = _common.validate(faces, frames)
    _common.check_target(path, overwrite)
    gltf, blob = build(faces, frames, fps, interpolation, name)
    if path.lower().endswith(".glb"):
        data = _glb(_json_bytes(gltf), blob)
    else:
        gltf.buffers[0].uri = "data:application/octet-stream;base64," + base64.b64encode(blob).decode()
        data = _json_bytes(gltf)
    _common.write_bytes(path, lambda fh: fh.write(data), overwrite)
    return [path]
