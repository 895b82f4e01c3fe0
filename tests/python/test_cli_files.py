"""The command line never loses an existing output: without --force it refuses to replace
one; with --force a run that fails (bad input, bad options, a damaged stream, a failure
while writing) leaves it byte-identical; and no temporary file is left behind."""
import os
import struct
import subprocess
import sys

import numpy as np
import pytest

import sac
from sac import cli
from conftest import make_animation

PRECIOUS = b"an existing output that must survive\n"


@pytest.fixture
def work(tmp_path):
    faces, frames = make_animation(nx=5, ny=4, t=3)
    inp = tmp_path / "in.npz"
    np.savez(inp, faces=faces, frames=frames)
    stream = tmp_path / "in.sac"
    stream.write_bytes(sac.encode(faces, frames, backend="cpu"))
    return tmp_path, inp, stream


def _precious(path):
    path.write_bytes(PRECIOUS)
    return path


def _listing(folder):
    return sorted(p.name for p in folder.iterdir())


def _run(args, capsys):
    code = cli.main(["--quiet"] + [str(a) for a in args])
    return code, capsys.readouterr().err


def test_encode_refuses_an_existing_output(work, capsys):
    tmp, inp, _ = work
    out = _precious(tmp / "out.sac")
    before = _listing(tmp)
    code, err = _run(["encode", inp, out], capsys)
    assert code == 1 and "exists" in err and "--force" in err
    assert out.read_bytes() == PRECIOUS
    assert _listing(tmp) == before


def test_decode_refuses_an_existing_output(work, capsys):
    tmp, _, stream = work
    out = _precious(tmp / "out.npz")
    before = _listing(tmp)
    code, err = _run(["decode", stream, out], capsys)
    assert code == 1 and "exists" in err
    assert out.read_bytes() == PRECIOUS
    assert _listing(tmp) == before


def test_force_replaces_the_output(work, capsys):
    tmp, inp, stream = work
    out = _precious(tmp / "out.sac")
    code, _ = _run(["encode", inp, out, "--force", "--backend", "cpu"], capsys)
    assert code == 0 and sac.info(out.read_bytes())["nframes"] == 3
    dec = _precious(tmp / "dec.npz")
    code, _ = _run(["decode", stream, dec, "--force", "--backend", "cpu"], capsys)
    assert code == 0
    faces, frames = sac.load(dec)
    assert frames.shape == (3, 20, 3)
    assert not [n for n in os.listdir(tmp) if n.endswith(".tmp")]


@pytest.mark.parametrize("case", ["nan-input", "bad-option", "missing-input", "missing-folder"])
def test_failed_encode_with_force_keeps_the_output(work, capsys, case):
    tmp, inp, _ = work
    out = _precious(tmp / "out.sac")
    args = ["encode", inp, out, "--force", "--backend", "cpu"]
    if case == "nan-input":
        faces, frames = sac.load(inp)
        frames[1, 3, 0] = np.nan
        bad = tmp / "nan.npz"
        np.savez(bad, faces=faces, frames=frames)
        args[1] = bad
    elif case == "bad-option":
        args += ["--mode", "paper", "--bases", "100000"]
    elif case == "missing-input":
        args[1] = tmp / "nowhere.npz"
    else:
        args[2] = tmp / "no-such-folder" / "out.sac"
    before = _listing(tmp)
    code, err = _run(args, capsys)
    assert code == 1 and err.startswith("sac: error:"), err
    assert out.read_bytes() == PRECIOUS
    assert _listing(tmp) == before


def _damaged(stream, how):
    data = stream.read_bytes()
    if how == "truncated":
        return data[:len(data) - 20]
    if how == "crc":
        b = bytearray(data)
        b[len(b) // 2] ^= 0x40
        return bytes(b)
    if how == "garbage":
        return data + b"junk"
    if how == "not-a-stream":
        return b"hello, world" * 10
    raise AssertionError(how)


@pytest.mark.parametrize("how", ["truncated", "crc", "garbage", "not-a-stream"])
def test_failed_decode_with_force_keeps_the_output(work, capsys, how):
    tmp, _, stream = work
    bad = tmp / "bad.sac"
    bad.write_bytes(_damaged(stream, how))
    out = _precious(tmp / "out.npz")
    before = _listing(tmp)
    code, err = _run(["decode", bad, out, "--force", "--backend", "cpu"], capsys)
    assert code == 1 and err.startswith("sac: error: SAC_ERROR_"), err
    assert out.read_bytes() == PRECIOUS
    assert _listing(tmp) == before


@pytest.mark.parametrize("command", ["encode", "decode"])
def test_a_failure_while_writing_keeps_the_output(work, capsys, monkeypatch, command):
    """The move into place fails (a full disk, a permission): the old file stays, and the
    temporary file is removed."""
    tmp, inp, stream = work
    out = _precious(tmp / ("out.sac" if command == "encode" else "out.npz"))
    before = _listing(tmp)

    def no_replace(src, dst):
        raise OSError(28, "No space left on device (simulated)")
    monkeypatch.setattr(os, "replace", no_replace)
    args = ["encode", inp, out] if command == "encode" else ["decode", stream, out]
    code, err = _run(args + ["--force", "--backend", "cpu"], capsys)
    assert code == 1 and "No space left" in err, err
    assert out.read_bytes() == PRECIOUS
    assert _listing(tmp) == before


def test_an_output_that_appears_during_the_run_is_not_clobbered(work, capsys, monkeypatch):
    """Without --force the file is linked into place, which fails if it exists by then."""
    tmp, inp, _ = work
    out = tmp / "late.sac"
    real_encode = sac.encode

    def encode_then_someone_writes(*args, **kwargs):
        data = real_encode(*args, **kwargs)
        _precious(out)
        return data
    monkeypatch.setattr(sac, "encode", encode_then_someone_writes)
    code, err = _run(["encode", inp, out, "--backend", "cpu"], capsys)
    assert code == 1 and "exists" in err
    assert out.read_bytes() == PRECIOUS
    assert not [n for n in os.listdir(tmp) if n.endswith(".tmp")]


def test_the_command_line_process_refuses_and_keeps(work):
    """The real `python -m sac`: exit status 1, a one-line message, the file kept."""
    tmp, inp, stream = work
    out = _precious(tmp / "out.sac")
    r = subprocess.run([sys.executable, "-m", "sac", "encode", str(inp), str(out)], capture_output=True, text=True,
                       timeout=120)
    assert r.returncode == 1 and "exists" in r.stderr and "Traceback" not in r.stderr
    assert out.read_bytes() == PRECIOUS
    bad = tmp / "bad.sac"
    data = bytearray(stream.read_bytes())
    struct.pack_into("<H", data, 8, 7)  # a newer major version
    bad.write_bytes(bytes(data))
    r = subprocess.run([sys.executable, "-m", "sac", "decode", str(bad), str(out), "--force"], capture_output=True,
                       text=True, timeout=120)
    assert r.returncode == 1 and "SAC_ERROR_UNSUPPORTED_VERSION" in r.stderr and "Traceback" not in r.stderr
    assert out.read_bytes() == PRECIOUS


def test_reorder_faces_from_the_command_line_keeps_the_vertex_order(work, capsys):
    tmp, inp, _ = work
    out = tmp / "faces.sac"
    code, err = _run(["encode", inp, out, "--reorder-faces"], capsys)
    assert code == 0, err
    info = sac.info(out.read_bytes())
    assert info["face_order_free"] and not info["order_free"]


def test_both_error_targets_from_the_command_line(work, capsys):
    tmp, inp, _ = work
    z = np.load(inp)
    faces, frames = z["faces"], z["frames"]
    out = tmp / "both.sac"
    code, err = _run(["encode", inp, out, "--target-sted", 0.02, "--target-kg", 0.05], capsys)
    assert code == 0, err
    _, dec = sac.decode(out.read_bytes())
    assert sac.kg_error(frames, dec) <= 0.05 and sac.sted(faces, frames, dec) <= 0.02
    code, err = _run(["encode", inp, tmp / "bad.sac", "--target-kg", 0.5, "--target-bpvf", 2.0], capsys)
    assert code != 0 and "target_bpvf" in err
    assert not (tmp / "bad.sac").exists()
