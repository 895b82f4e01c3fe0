"""Shared pytest fixtures: the test-data folder and a small generated animation.

The real animations live outside the repository, in ../shared/data next to it (see its
README); tests that need them skip, saying why, where that folder or file is absent.
"""
import pathlib

import numpy as np
import pytest

#: ../shared/data beside the repository root (tests/python/conftest.py -> repo -> its parent).
SHARED_DATA = pathlib.Path(__file__).resolve().parents[2].parent / "shared" / "data"


def shared_data_path(name=None):
    """The shared data folder, or the file `name` in it (e.g. "pjump.npz"); skips the calling
    test when it is absent."""
    if not SHARED_DATA.is_dir():
        pytest.skip("shared test data not found: %s is not a folder" % SHARED_DATA)
    if name is None:
        return SHARED_DATA
    p = SHARED_DATA / name
    if not p.is_file():
        pytest.skip("shared test data file not found: %s" % p)
    return p


@pytest.fixture
def shared_data():
    """pathlib.Path of ../shared/data; skips the test when the folder is absent."""
    return shared_data_path()


@pytest.fixture
def shared_animation():
    """Loader of a shared animation by name: shared_animation("pjump", frames=10) returns
    (faces int32 (m,3), frames float32 (t,n,3)), read with numpy alone; skips if absent.
    `frames` keeps only the first that many frames."""
    def get(name, frames=None):
        with np.load(shared_data_path(name + ".npz")) as z:
            faces = np.ascontiguousarray(z["faces"], dtype=np.int32)
            x = z["frames"] if frames is None else z["frames"][:frames]
            return faces, np.ascontiguousarray(x, dtype=np.float32)
    return get


def grid_sheet(g):
    """A g x g grid on the unit square, two triangles per cell, consistently oriented:
    (faces int32 (m, 3), u, v) with u, v the vertices' coordinates (g*g each, row by row)."""
    faces = []
    for y in range(g - 1):
        for x in range(g - 1):
            a = y * g + x
            faces += [(a, a + 1, a + g + 1), (a, a + g + 1, a + g)]
    u, v = np.meshgrid(np.linspace(0, 1, g), np.linspace(0, 1, g))
    return np.array(faces, dtype=np.int32), u.ravel(), v.ravel()


def make_animation(nx=7, ny=5, t=6, seed=0):
    """A small deterministic animation: an nx-by-ny grid sheet (2*(nx-1)*(ny-1) triangles,
    open, disk topology) bending in a travelling wave, with a little noise so that positions
    are not round decimals. Returns (faces int32 (m,3), frames float32 (t, nx*ny, 3))."""
    rng = np.random.default_rng(seed)
    u, v = np.meshgrid(np.linspace(-1.0, 1.0, nx), np.linspace(-0.7, 0.7, ny), indexing="xy")
    u, v = u.ravel(), v.ravel()
    idx = np.arange(nx * ny).reshape(ny, nx)
    a, b = idx[:-1, :-1].ravel(), idx[:-1, 1:].ravel()
    c, d = idx[1:, :-1].ravel(), idx[1:, 1:].ravel()
    faces = np.concatenate([np.stack([a, b, d], 1), np.stack([a, d, c], 1)]).astype(np.int32)
    frames = np.empty((t, nx * ny, 3), np.float32)
    for k in range(t):
        ph = 2.0 * np.pi * k / max(t, 1)
        frames[k, :, 0] = u
        frames[k, :, 1] = v
        frames[k, :, 2] = 0.3 * np.sin(2.0 * u + ph) * np.cos(1.5 * v)
    frames += rng.normal(scale=1e-3, size=frames.shape).astype(np.float32)
    return faces, frames


@pytest.fixture
def small_anim():
    """(faces, frames) of make_animation(): 35 vertices, 48 triangles, 6 frames."""
    return make_animation()


@pytest.fixture
def anim_factory():
    """make_animation itself, for tests that need other sizes: anim_factory(nx, ny, t, seed)."""
    return make_animation


def stream_sections(data):
    """(offset, type, length) of every section of a libsac stream (after the 12-byte preamble
    and the 52-byte header; doc/format.md)."""
    out, pos = [], 64
    while pos < len(data):
        typ, length = data[pos], int.from_bytes(data[pos + 4:pos + 8], "little")
        out.append((pos, typ, length))
        pos += 12 + length
    return out


def stream_recrc(data, offset, length):
    """Recomputes the crc32 of the section at offset (data: a bytearray), after an edit."""
    import zlib
    body = bytes(data[offset:offset + 8 + length])
    data[offset + 8 + length:offset + 12 + length] = zlib.crc32(body).to_bytes(4, "little")


def check_every_prefix(data, reconstruction, cuts=300, backend="cpu"):
    """Cuts a predictive stream at about `cuts` places through it: each prefix is refused, or
    decodes (on `backend`) frames equal to the encoder's reconstruction until it fails cleanly
    (a SacError), and only a prefix that lacks no more than the END section decodes every
    frame."""
    import sac
    nframes = len(reconstruction)
    for cut in range(len(data) - 1, 0, -max(1, len(data) // cuts)):
        try:
            d = sac.Decoder(data[:cut], backend=backend)
        except sac.SacError:
            continue
        got = 0
        try:
            for f in range(nframes):
                assert np.array_equal(d.next_frame(), reconstruction[f]), (cut, f)
                got += 1
        except sac.SacError:
            pass
        d.close()
        assert got < nframes or cut >= len(data) - 16, cut
