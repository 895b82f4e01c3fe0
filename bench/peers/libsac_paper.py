"""libsac in paper mode (the method of the paper's section 3), swept over bases and bits.
See libsac.py."""
from . import libsac as _s

NAME = "sac_paper"
LABEL = "libsac paper mode"
available, version, match, decode = _s.available, _s.version, _s.match, _s.decode


def grid(quick=False):
    if quick:
        return [{"bases": l, "bits": b} for l in (25, 100) for b in (8, 18)]
    # Bits barely move paper mode's error (the bases' truncation dominates it): 8 and the
    # paper's 18 bound the curve, and 12 lay on no front in the measured sweeps.
    runs = [{"bases": l, "bits": b} for l in (10, 25, 50, 100, 200) for b in (8, 18)]
    # order-free, as the predictive mode's reorder runs and the peers' Draco connectivity are
    # (the paper mode's connectivity is the triangle list in traversal order: its MESH format
    # is unchanged); where its low rates lie
    return runs + [{"bases": l, "bits": 8, "reorder": True} for l in (10, 25, 50, 100)]


def encode(faces, frames, bases=100, bits=18, **options):
    return _s.encode_any(faces, frames, mode="paper", bases=bases, bits=bits, **options)
