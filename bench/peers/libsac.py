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


def grid(quick=False):
    steps = (0.01, 0.04) if quick else (0.005, 0.01, 0.015, 0.02, 0.03, 0.04, 0.06, 0.08, 0.12, 0.16, 0.24, 0.32)
    # and the encoder's own rate control, aimed at each STED of the quality ladder
    return [{"step": s} for s in steps] + ([] if quick else [{"target_sted": s} for s in (0.01, 0.02, 0.03, 0.05, 0.1)])


def encode(faces, frames, **options):
    import sac
    return sac.encode(faces, frames, mode=MODE, backend=BACKEND, **options)


def decode(data):
    import sac
    return sac.decode(data, backend=BACKEND)


def match(faces, frames, data):
    return np.arange(frames.shape[1])
