"""The Blender add-on (sac.blender), installed from its zip into Blender run headless (bpy in a
process of its own): an armature animation (bones and a shape key) and a cloth simulation are
exported with File > Export > libsac, imported back with File > Import > libsac and played;
the played vertices are the decoded frames, whose error against Blender's evaluation of the
input is the one the codec reports and within the target. A mesh whose topology changes is
refused with a report naming the frame. Skips, saying why, without a python with bpy."""
import json
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import sac
from sac.formats import _bpy

SCENES = pathlib.Path(__file__).resolve().with_name("test_blender_scenes.py")
needs_bpy = pytest.mark.skipif(_bpy.python() is None, reason=_bpy.why_not())


@pytest.fixture(scope="module")
def addon_zip(tmp_path_factory):
    out = tmp_path_factory.mktemp("addon") / "sac_libsac.zip"
    r = subprocess.run([sys.executable, "-m", "sac.blender", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    return out


def run_addon(tmp_path, monkeypatch, addon_zip, kind, **extra):
    # Blender's user folders (where the add-on is installed) inside the test's folder
    monkeypatch.setenv("BLENDER_USER_RESOURCES", str(tmp_path / "blender-user"))
    monkeypatch.setenv("BLENDER_USER_SCRIPTS", str(tmp_path / "blender-user" / "scripts"))
    params = dict({"zip": str(addon_zip), "kind": kind, "frames": 10, "sac": str(tmp_path / (kind + ".sac")),
                   "target": "STED", "value": 0.01, "mode": "predictive", "out": str(tmp_path / "addon.npz")}, **extra)
    (tmp_path / "addon.json").write_text(json.dumps(params))
    _bpy.run_script("the add-on test", SCENES, ["addon", tmp_path / "addon.json"])
    with np.load(params["out"]) as z:
        return params, {k: z[k] for k in z.files}


def test_the_zip_holds_the_addon_and_sac(addon_zip, tmp_path):
    import zipfile
    names = zipfile.ZipFile(addon_zip).namelist()
    assert "sac_libsac/__init__.py" in names and "sac_libsac/_vendor/sac/libsac.so" in names
    assert "sac_libsac/_vendor/sac/codec.py" in names and "sac_libsac/_vendor/sac/formats/_bpy_runner.py" in names
    assert not any("/sac/blender/" in n for n in names)
    r = subprocess.run([sys.executable, "-m", "sac.blender", str(addon_zip)], capture_output=True, text=True)
    assert r.returncode == 1 and "exists" in r.stderr


def check_round_trip(params, out):
    data = pathlib.Path(params["sac"]).read_bytes()
    faces, decoded = sac.decode(data)
    scene = out["scene"].astype(np.float32)
    assert np.array_equal(faces, out["faces"])
    assert out["played"].shape == scene.shape == decoded.shape
    assert np.allclose(out["played"], decoded, rtol=0, atol=1e-6)        # the clip plays its decoded frames
    idx = out["scrub_frames"] - 1
    assert np.allclose(out["scrubbed"], decoded[idx], rtol=0, atol=1e-6)   # seeks, backwards too
    figures = json.loads(str(out["figures"]))
    sted = sac.sted(faces, scene, out["played"].astype(np.float32))
    kg = sac.kg_error(scene, out["played"].astype(np.float32))
    assert abs(sted - figures["sted"]) <= 1e-4 * max(figures["sted"], 1e-3)   # the error the export reported
    assert abs(kg - figures["kg"]) <= 1e-3 * max(figures["kg"], 1e-3)
    assert sted <= params["value"] * 1.05                                      # within the target asked
    assert figures["bytes"] == len(data) and figures["frames"] == len(scene)
    assert list(out["held"]) == ["Decoder", "sac.codec"]                       # frames decoded one at a time
    return scene, decoded


@needs_bpy
def test_armature_animation_round_trip(tmp_path, monkeypatch, addon_zip):
    params, out = run_addon(tmp_path, monkeypatch, addon_zip, "armature")
    scene, _ = check_round_trip(params, out)
    assert np.abs(scene[-1] - scene[0]).max() > 0.5                           # the bones and the shape key moved it


@needs_bpy
def test_paper_mode_export(tmp_path, monkeypatch, addon_zip):
    """The mode is an export option: the paper's method (its bases capped at n - 1 here)."""
    params, out = run_addon(tmp_path, monkeypatch, addon_zip, "armature", mode="paper")
    data = pathlib.Path(params["sac"]).read_bytes()
    info = sac.info(data)
    assert info["mode"] == "paper" and info["bases"] <= info["nverts"] - 1
    faces, decoded = sac.decode(data)
    assert np.allclose(out["played"], decoded, rtol=0, atol=1e-6)
    figures = json.loads(str(out["figures"]))
    assert abs(sac.kg_error(out["scene"].astype(np.float32), decoded) - figures["kg"]) <= 1e-3 * figures["kg"]


@needs_bpy
def test_cloth_simulation_round_trip(tmp_path, monkeypatch, addon_zip):
    params, out = run_addon(tmp_path, monkeypatch, addon_zip, "cloth", target="KG", value=0.5)
    data = pathlib.Path(params["sac"]).read_bytes()
    faces, decoded = sac.decode(data)
    assert np.allclose(out["played"], decoded, rtol=0, atol=1e-6)
    scene = out["scene"].astype(np.float32)
    assert np.abs(scene[-1] - scene[0]).max() > 0.1                           # the cloth fell
    figures = json.loads(str(out["figures"]))
    assert sac.kg_error(scene, decoded) <= 0.5 * 1.05
    assert abs(sac.kg_error(scene, decoded) - figures["kg"]) <= 1e-3 * figures["kg"]


@needs_bpy
def test_topology_change_is_reported_with_its_frame(tmp_path, monkeypatch, addon_zip):
    params, out = run_addon(tmp_path, monkeypatch, addon_zip, "build", frames=6)
    msg = str(out["export_error"])
    assert "changes topology at frame 2" in msg and "'Growing'" in msg, msg
    assert not pathlib.Path(params["sac"]).exists()
