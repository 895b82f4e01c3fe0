"""libsac itself, through its Python API (sac.encode / sac.decode), swept over its options.

Two methods: "sac" is the library's default, predictive mode (every frame on one grid, each
vertex predicted from the deformation gradient of its decoded neighbourhood), swept over the
grid step (in units of frame 0's mean edge length); "sac_paper" (libsac_paper.py) is the paper's
method, swept over bases and descriptor bits. The stream is libsac's own; decode() returns the
vertices in the input order, so no matching is needed.
"""
import numpy as np

NAME = "sac"
LABEL = "libsac predictive"
BACKEND = "cpu"  # rd.py --backend sets it (for both libsac methods)
MODE = "predictive"


def available():
    try:
        import sac  # noqa: F401
    except Exception as e:  # the library not built or not found: say why
        return False, "import sac failed: %s" % e
    return True, ""


def version():
    import sac
    return sac.__version__


#: The STED of each level of the quality ladder (bench/plots.py).
LADDER_STED = (0.01, 0.02, 0.03, 0.05, 0.1)


def grid(quick=False):
    steps = (0.01, 0.04) if quick else (0.005, 0.01, 0.015, 0.02, 0.03, 0.04, 0.06, 0.08, 0.12, 0.16, 0.24, 0.32)
    runs = [{"step": s} for s in steps]
    if quick:
        return runs
    # the encoder's own rate control, aimed at each STED of the quality ladder: the order kept,
    # and order-free (reorder: the traversal connectivity coder, vertices renumbered as Draco's
    # are); at the two loosest levels KG has room to spare, so also without the drift cap
    runs += [{"target_sted": s} for s in LADDER_STED]
    runs += [{"target_sted": s, "reorder": True} for s in LADDER_STED]
    runs += [{"target_sted": s, "drift_max": float("inf")} for s in LADDER_STED[3:]]
    runs += [{"target_sted": s, "reorder": True, "drift_max": float("inf")} for s in LADDER_STED[3:]]
    # format 1.4: the vertex order kept, only the faces in the traversal coder's order
    runs += [{"target_sted": s, "reorder": "faces"} for s in LADDER_STED]
    runs += [{"target_sted": s, "reorder": "faces", "drift_max": float("inf")} for s in LADDER_STED[3:]]
    return runs


#: reorder runs: the vertex map of each stream, for match() (the map is the encoder's output,
#: not stream content: the harness needs it only to compare with the input's order)
_MAPS = {}


def encode_any(faces, frames, **options):
    """sac.encode; for a reorder run it keeps the vertex map for match()."""
    import sac
    if options.get("reorder") is not True:  # "faces" keeps the vertex order: no map
        return sac.encode(faces, frames, backend=BACKEND, **options)
    res = sac.encode_with_details(faces, frames, backend=BACKEND, **options)
    _MAPS[hash(res.data)] = res.stats["vertex_map"]
    return res.data


def encode(faces, frames, **options):
    return encode_any(faces, frames, mode=MODE, **options)


def decode(data):
    import sac
    return sac.decode(data, backend=BACKEND)


def match(faces, frames, data):
    m = _MAPS.pop(hash(data), None)
    return np.arange(frames.shape[1]) if m is None else m
