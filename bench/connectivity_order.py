"""What keeping the input's vertex and face order costs the connectivity coder.

    python3 bench/connectivity_order.py [NAME,NAME,...]   (default: the five of the Pareto table)

libsac's MESH section keeps the input's face and vertex order exactly. This measures the
section (at a grid step of 50 mean edge lengths, where the positions cost almost nothing) for
frame 0 as given, and for the same mesh with its faces in a depth-first order over the most
recently opened edge and its vertices renumbered by first use: the order an order-free coder
would choose; and the stream of `reorder=True`, whose MESH section (format 1.3) holds the
traversal coder's connectivity (coding/mesh_traversal.c: the decoder rebuilds the faces in its
own order, the gates implicit); the stream of `reorder="faces"` (format 1.4: that and the
vertex numbering); and which connectivity the encoder picks for the input's order (format 1.5:
0, the triangle list, or 3, the traversal, the numbering and the face order, whichever is
smaller). Every stream is decoded and checked. Bits per vertex; the peers' Draco connectivity
(bench/peers/_common.encode_connectivity) is beside them when DracoPy is there. The encoder
with tuning={"keep_orders_traversal": 0} gives libsac 0.5.0's input-order column (the list always).
"""
import pathlib
import sys

import numpy as np

import sac

ROOT = pathlib.Path(__file__).resolve().parents[1]
DATA = ROOT.parent / "shared" / "data"
DEFAULT = "horse_collapse,pdance,pjump,chickencrossing,samba"


def traversal(faces):
    """Faces depth-first over the most recently opened edge, each rotated to start at the
    edge it was reached by; then vertices renumbered by first use. Returns (faces2, newid)."""
    edge_faces = {}
    for j, f in enumerate(faces):
        for k in range(3):
            a, b = int(f[k]), int(f[(k + 1) % 3])
            edge_faces.setdefault((min(a, b), max(a, b)), []).append(j)
    done = np.zeros(len(faces), bool)
    order = []
    for s in range(len(faces)):
        if done[s]:
            continue
        done[s] = True
        order.append((s, 0))
        stack = [(int(faces[s][k]), int(faces[s][(k + 1) % 3])) for k in range(3)]
        while stack:
            a, b = stack.pop()
            for g in edge_faces[(min(a, b), max(a, b))]:
                if done[g]:
                    continue
                done[g] = True
                fg = [int(x) for x in faces[g]]
                rot = next(k for k in range(3) if {fg[k], fg[(k + 1) % 3]} == {a, b})
                order.append((g, rot))
                stack += [(fg[k], fg[(k + 1) % 3]) for k in range(3) if {fg[k], fg[(k + 1) % 3]} != {a, b}]
                break
    out = np.array([np.roll(faces[j], -r) for j, r in order])
    n = int(faces.max()) + 1
    newid = -np.ones(n, np.int64)
    count = 0
    for v in out.ravel():
        if newid[v] < 0:
            newid[v] = count
            count += 1
    newid[newid < 0] = np.arange(count, count + int((newid < 0).sum()))
    return newid[out].astype(np.int32), newid


def mesh_bits(faces, frame0, reorder=False):
    res = sac.encode_with_details(faces, frame0[None], step=50.0, reorder=reorder, backend="cpu")
    data = res.data
    dec_faces, _ = sac.decode(data, backend="cpu")
    if reorder is True:  # the input's faces, renumbered and rotated, as a set
        vm = res.stats["vertex_map"].astype(np.int64)
        canon = lambda f: sorted(tuple(np.roll(t, -int(np.argmin(t)))) for t in f)  # noqa: E731
        assert canon(vm[faces]) == canon(dec_faces.astype(np.int64))
    elif reorder == "faces":  # the input's faces as a set, the numbering the input's
        canon = lambda f: sorted(tuple(np.roll(t, -int(np.argmin(t)))) for t in f)  # noqa: E731
        assert canon(faces.astype(np.int64)) == canon(dec_faces.astype(np.int64))
    else:
        assert np.array_equal(dec_faces, faces)
    pos = 64
    while pos < len(data):  # the MESH section (type 1), framing included
        typ, length = data[pos], int.from_bytes(data[pos + 4:pos + 8], "little")
        if typ == 1:
            return 8 * (length + 12) / frame0.shape[0], sac.info(data)["connectivity"]
        pos += 12 + length
    raise RuntimeError("no MESH section")


def main():
    sys.path.insert(0, str(ROOT))
    try:
        from bench.peers import _common as peers_common
        peers_common.encode_connectivity  # noqa: B018 (DracoPy may be missing)
        draco = peers_common.DracoPy is not None
    except Exception:
        draco = False
    print("| animation | vertices | input order (connectivity) | traversal order | vertex order kept (reorder=\"faces\") "
          "| traversal coder (reorder) | Draco |")
    print("|---|---|---|---|---|---|---|")
    for name in (sys.argv[1] if len(sys.argv) > 1 else DEFAULT).split(","):
        with np.load(DATA / (name + ".npz")) as z:
            faces, frame0 = np.ascontiguousarray(z["faces"], dtype=np.int32), z["frames"][0]
        faces2, newid = traversal(faces)
        frame2 = np.empty_like(frame0)
        frame2[newid] = frame0
        dr = "-"
        if draco:
            conn, _ = peers_common.encode_connectivity(faces, frame0)
            dr = "%.1f" % (8 * len(conn) / len(frame0))
        kept, c = mesh_bits(faces, frame0)
        print("| %s | %d | %.1f (%d) | %.1f | %.1f | %.1f | %s |" % (
            name, len(frame0), kept, c, mesh_bits(faces2, frame2)[0], mesh_bits(faces, frame0, "faces")[0],
            mesh_bits(faces, frame0, True)[0], dr), flush=True)


if __name__ == "__main__":
    main()
