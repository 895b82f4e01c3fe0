"""The decoder as WebAssembly (web/) in a real headless browser: Debian's chromium driven by
puppeteer-core over a static server on 127.0.0.1 (web/test/run_browser.mjs).

Every frame the browser decodes (the package's build; web/bench.py also checks the optional
SIMD128 build's) must equal sac.decode's bit for bit (a SHA-256 per frame of its float32
bytes); a paper-mode stream is refused with SAC_ERROR_UNSUPPORTED; damaged streams throw the
error sac.decode raises, at the same frame, and the page keeps working; the three.js loader's
geometry follows the frames; the player's screenshot shows a rendered mesh. Set-up: bash web/setup.sh (apt emscripten and chromium,
npm ci in web/, web/build.sh). Skips, saying what is missing, without it; SAC_EXPECT_WEB=1
(CI) makes a missing piece a failure instead. The package: `npm pack` in web/ holds the module.
SAC_WEB_SCREENSHOT=doc/img/web_player.png copies the player's screenshot there (the README's).
"""
import hashlib
import json
import os
import pathlib
import shutil
import struct
import subprocess
import zlib

import numpy as np
import pytest

import sac

ROOT = pathlib.Path(__file__).resolve().parents[2]
WEB = ROOT / "web"
SAMPLE = ROOT / "python" / "sac" / "data" / "cloth_vellum_drape.npz"
CHROMIUM = os.environ.get("CHROMIUM", "/usr/bin/chromium")
BUILDS = ("plain",)


def _missing():
    why = []
    if not shutil.which("emcc"):
        why.append("emcc (apt: emscripten)")
    if not os.access(CHROMIUM, os.X_OK):
        why.append("chromium at %s (apt: chromium; or set CHROMIUM)" % CHROMIUM)
    if not shutil.which("node"):
        why.append("node")
    for m in ("puppeteer-core", "three", "draco3d", "meshoptimizer"):
        if not (WEB / "node_modules" / m / "package.json").is_file():
            why.append("web/node_modules/%s (npm ci in web/)" % m)
    return why


_MISSING = _missing()
if _MISSING and os.environ.get("SAC_EXPECT_WEB") == "1":
    raise RuntimeError("SAC_EXPECT_WEB=1 but the web toolchain is incomplete: " + ", ".join(_MISSING))
pytestmark = [
    pytest.mark.skipif(bool(_MISSING), reason="web toolchain missing (bash web/setup.sh): " + ", ".join(_MISSING)),
    # The WebAssembly build has no OpenCL: tools/test.sh runs these once, in its PoCL pass.
    pytest.mark.skipif(os.environ.get("SAC_EXPECT_NO_OPENCL") == "1",
                       reason="the browser tests do not depend on OpenCL: they run in the pass with PoCL"),
]


def _sha(a, dtype):
    return hashlib.sha256(np.ascontiguousarray(a, dtype=dtype).tobytes()).hexdigest()


def _expect(data):
    """What sac (the full C build) gives for a stream: the open error's name, or the frames'
    hashes up to the first frame error and that error's name."""
    try:
        dec = sac.Decoder(data)
    except sac.SacError as e:
        return {"open_error": e.name}
    out = {"faces": _sha(dec.faces, np.uint32), "frames": [], "frame_error": None, "nframes": dec.nframes,
           "nverts": dec.nverts, "ntris": dec.info["ntris"]}
    try:
        for f in dec:
            out["frames"].append(_sha(f, np.float32))
    except sac.SacError as e:
        out["frame_error"] = e.name
    dec.close()
    if out["frame_error"] is None:  # the frames as decoded, without the output post-filter
        out["unfiltered"] = [_sha(f, np.float32) for f in sac.decode(data, postfilter=False)[1]]
    return out


def _damage(data, frac, nbytes=4):
    b = bytearray(data)
    at = int(len(b) * frac)
    for k in range(nbytes):
        b[at + k] ^= 0x5A
    return bytes(b)


@pytest.fixture(scope="module")
def web_run(tmp_path_factory):
    """Builds the module (incremental), encodes the streams, runs the browser once; returns
    (results, expected per stream name, the data folder)."""
    subprocess.run(["bash", str(WEB / "build.sh")], check=True, timeout=600, stdout=subprocess.DEVNULL)
    data_dir = tmp_path_factory.mktemp("web_data")
    out_dir = tmp_path_factory.mktemp("web_out")
    faces, frames = sac.load(str(SAMPLE))
    cloth = sac.encode(faces, frames)
    streams = {
        "cloth": cloth,
        # other predictive-mode paths: random access frames, P-only groups, renumbered
        # vertices, vertex steps, no post-filter, a coarser grid
        "cloth_options": sac.encode(faces, frames[::2], iframe_period=7, gop=1, reorder=True, vertex_steps=True,
                                    temporal_filter=False, step=0.08),
        "cloth_gop16": sac.encode(faces, frames[:40], gop=16, reorder="faces", iframe_period=16, step=0.3),
        "paper": sac.encode(faces, frames[:3], mode="paper", bases=10, bits=8),
        "truncated": cloth[: len(cloth) * 3 // 5],
        "damaged_frame": _damage(cloth, 0.7),
        "damaged_header": _damage(cloth, 0.0, 2),
        "not_a_stream": bytes(range(256)) * 4,
        "empty": b"",
    }
    for name, d in streams.items():
        (data_dir / (name + ".sac")).write_bytes(d)
    peers = frames[:10]  # the benchmark's peers, checked here on 10 frames (web/bench.py times all)
    (data_dir / "frames.f32").write_bytes(np.ascontiguousarray(peers, dtype=np.float32).tobytes())
    (data_dir / "faces.u32").write_bytes(np.ascontiguousarray(faces, dtype=np.uint32).tobytes())
    manifest = {
        "builds": list(BUILDS),
        "streams": [{"name": n, "file": n + ".sac"} for n in streams],
        "loader": {"file": "cloth.sac", "frames": [0, 31, 32, 5]},
        "player": {"file": "cloth.sac", "frames": [0, 45], "fps": 30, "bad": "damaged_header.sac", "play": 6},
        "bench": {"sac": "cloth.sac", "raw": "frames.f32", "faces": "faces.u32", "nverts": int(frames.shape[1]),
                  "nframes": int(peers.shape[0]), "draco_bits": 12},
    }
    (data_dir / "manifest.json").write_text(json.dumps(manifest))
    proc = subprocess.run(["node", str(WEB / "test" / "run_browser.mjs"), "--data", str(data_dir), "--out", str(out_dir),
                           "--bench", "1", "--timeout", "240"], capture_output=True, text=True, timeout=300)
    results_file = out_dir / "results.json"
    assert results_file.is_file(), "run_browser.mjs wrote no results: rc %d\n%s\n%s" % (proc.returncode, proc.stdout, proc.stderr)
    results = json.loads(results_file.read_text())
    assert proc.returncode == 0 and "error" not in results, "the browser run failed: %s\n%s\nconsole: %s" % (
        results.get("error"), proc.stderr, results.get("console"))
    expected = {n: _expect(d) for n, d in streams.items()}
    if os.environ.get("SAC_WEB_SCREENSHOT"):  # where the README's picture comes from
        shutil.copyfile(results["player"][-1]["shot"], os.environ["SAC_WEB_SCREENSHOT"])
    return results, expected, streams


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize("name", ["cloth", "cloth_options", "cloth_gop16"])
def test_browser_frames_bit_identical(web_run, build, name):
    results, expected, streams = web_run
    exp = expected[name]
    got = results["checks"]["builds"][build]["streams"][name]
    assert "openError" not in got, got.get("openError")
    assert got["info"]["mode"] == "predictive"
    assert (got["info"]["vertexCount"], got["info"]["triangleCount"], got["info"]["frameCount"]) == (
        exp["nverts"], exp["ntris"], exp["nframes"])
    assert got["info"]["byteLength"] == len(streams[name])
    assert got["faces"] == exp["faces"]
    assert exp["frame_error"] is None and "frameError" not in got, got.get("frameError")
    bad = [i for i, (a, b) in enumerate(zip(got["frames"], exp["frames"])) if a != b]
    assert len(got["frames"]) == exp["nframes"] and not bad, "frames differing from sac.decode's: %s" % bad[:10]
    # random access (seeks back and forth) and a range give the same frames
    for i, h in got["seeks"].items():
        assert h == exp["frames"][int(i)], "decodeFrame(%s) after seeking" % i
    first = got["range"]["first"]
    assert got["range"]["hashes"] == exp["frames"][first:first + len(got["range"]["hashes"])]
    assert got["afterEnd"]["errorName"] == "SAC_ERROR_END_OF_STREAM"
    assert got["outOfRange"]["type"] == "RangeError"
    # postfilter = false: sac.decode(postfilter=False)'s frames (the filtered ones where the stream has no filter)
    assert got["unfiltered"] == exp["unfiltered"]
    if name == "cloth":  # filtered: the filter moves frames
        assert got["unfiltered"] != got["frames"]
    if name == "cloth_options":  # coded without the filter
        assert got["unfiltered"] == got["frames"]
    assert got["postfilterArg"]["type"] == "TypeError"


def test_browser_build_and_version(web_run):
    results = web_run[0]["checks"]
    assert results["builds"]["plain"]["simd"] is False
    assert results["builds"]["plain"]["version"] == sac.__version__


@pytest.mark.parametrize("build", BUILDS)
def test_browser_refuses_paper_mode(web_run, build):
    results, expected, _ = web_run
    assert expected["paper"].get("open_error") is None and len(expected["paper"]["frames"]) == 3  # a valid stream
    err = results["checks"]["builds"][build]["streams"]["paper"]["openError"]
    assert err["type"] == "SacError" and err["errorName"] == "SAC_ERROR_UNSUPPORTED", err
    assert err["message"].startswith("SAC_ERROR_UNSUPPORTED: ") and "paper" in err["message"]


@pytest.mark.parametrize("build", BUILDS)
@pytest.mark.parametrize("name", ["truncated", "damaged_frame", "damaged_header", "not_a_stream", "empty"])
def test_browser_damaged_stream_throws_the_error(web_run, build, name):
    results, expected, _ = web_run
    exp = expected[name]
    got = results["checks"]["builds"][build]["streams"][name]
    if "open_error" in exp:
        assert "openError" in got, "the browser opened a stream sac.decode refuses (%s)" % exp["open_error"]
        assert got["openError"]["type"] == "SacError"
        assert got["openError"]["errorName"] == exp["open_error"], got["openError"]
        assert got["openError"]["message"].startswith(exp["open_error"])
    else:
        assert exp["frame_error"] is not None, "the damage went unnoticed by sac.decode: pick other bytes"
        err = got.get("frameError")
        assert err and err["type"] == "SacError" and err["errorName"] == exp["frame_error"], err
        assert err["at"] == len(exp["frames"])
        assert got["frames"] == exp["frames"], "the frames before the damaged one differ"


def test_browser_page_survives_errors(web_run):
    results, expected, _ = web_run
    assert results["checks"]["afterErrors"] == expected["cloth"]["frames"][0]
    assert results["alive"] is True
    assert not [c for c in results["console"] if c.startswith("pageerror")], results["console"]


def test_browser_api_argument_errors(web_run):
    results, expected, _ = web_run
    r = results["checks"]["apiErrors"]
    for k in ("openString", "openNumber"):
        assert r[k]["type"] == "TypeError" and "ArrayBuffer" in r[k]["message"], r[k]
    for k in ("outTooSmall", "facesTooSmall", "negativeFrame", "fractionalFrame", "rangePastEnd"):
        assert r[k]["type"] == "RangeError", (k, r[k])
    assert "9303 needed" in r["outTooSmall"]["message"]  # 3 x 3101 floats
    assert r["stillDecodes"] == expected["cloth"]["frames"][0]
    assert r["afterClose"]["type"] == "Error" and "after close" in r["afterClose"]["message"]
    assert r["closeTwice"] == "no error"


def test_player_plays_frames_decoded_in_its_worker(web_run):
    results, expected, _ = web_run
    p = results["playing"]
    st = p["state"]
    assert st["worker"] is True and st["fromWorker"] >= 6 and st["playing"] is False and st["error"] == ""
    assert p["hash"] == expected["cloth"]["frames"][st["frame"]], "the frame shown (%d) is not sac.decode's" % st["frame"]


def test_player_reports_a_damaged_stream(web_run):
    results, expected, _ = web_run
    bad = results["playerBad"]
    name = expected["damaged_header"]["open_error"]
    assert bad["failed"] == name
    assert bad["message"].startswith("Could not open the stream: " + name), bad["message"]
    assert bad["state"]["frame"] == -1 and bad["state"]["drawn"] >= 1  # still rendering
    assert not [c for c in results["console"] if c.startswith("pageerror")], results["console"]


def test_three_loader_geometry_follows_the_frames(web_run):
    results, expected, streams = web_run
    got = results["checks"]["loader"]
    faces, _ = sac.decode(streams["cloth"])
    assert got["frameCount"] == expected["cloth"]["nframes"]
    assert got["index"] == _sha(faces, np.uint32)
    for f, h in got["positions"].items():
        assert h == expected["cloth"]["frames"][int(f)], "the position attribute at frame %s" % f
        assert got["normals"][f]["nonUnit"] == 0
    # recomputed per frame (frames 0 and 5 are both flat: the same normals)
    assert len({got["normals"][f]["hash"] for f in ("0", "31", "32")}) == 3
    assert got["afterLoop"] == 1


def _read_png(path):
    """(h, w, channels) uint8 from an 8-bit, non-interlaced RGB or RGBA PNG (what chromium writes)."""
    b = pathlib.Path(path).read_bytes()
    assert b[:8] == b"\x89PNG\r\n\x1a\n"
    pos, idat, hdr = 8, b"", None
    while pos < len(b):
        n, kind = struct.unpack(">I4s", b[pos:pos + 8])
        chunk = b[pos + 8:pos + 8 + n]
        if kind == b"IHDR":
            hdr = struct.unpack(">IIBBBBB", chunk)
        elif kind == b"IDAT":
            idat += chunk
        pos += 12 + n
    w, h, depth, ctype, _, _, interlace = hdr
    assert depth == 8 and ctype in (2, 6) and interlace == 0, hdr
    c = 3 if ctype == 2 else 4
    raw = np.frombuffer(zlib.decompress(idat), dtype=np.uint8).reshape(h, 1 + w * c)
    img = np.zeros((h, w * c), dtype=np.int32)
    for y in range(h):
        ft, line = raw[y, 0], raw[y, 1:].astype(np.int32)
        prev = img[y - 1] if y else np.zeros(w * c, dtype=np.int32)
        if ft == 0:
            img[y] = line
        elif ft == 2:
            img[y] = (line + prev) & 255
        else:  # sub, average, paeth: sequential in x
            out = np.zeros(w * c, dtype=np.int32)
            for x in range(w * c):
                a = out[x - c] if x >= c else 0
                up = prev[x]
                ul = prev[x - c] if x >= c else 0
                if ft == 1:
                    p = a
                elif ft == 3:
                    p = (a + up) >> 1
                else:
                    pa, pb, pc = abs(up - ul), abs(a - ul), abs(a + up - 2 * ul)
                    p = a if pa <= pb and pa <= pc else up if pb <= pc else ul
                out[x] = (line[x] + p) & 255
            img[y] = out
    return img.reshape(h, w, c).astype(np.uint8)


def test_player_screenshot_shows_the_mesh(web_run):
    results = web_run[0]
    shots = results["player"]
    assert [s["state"]["frame"] for s in shots] == [0, 45]
    views = []
    for s in shots:
        assert s["state"]["error"] == "" and s["state"]["vertices"] == 3101 and s["state"]["drawn"] >= 1
        img = _read_png(s["shot"])[:, :, :3].astype(int)
        view = img[: img.shape[0] - 40]  # above the control bar
        background = np.array([0xF4, 0xF4, 0xF2])
        differs = np.abs(view - background).sum(axis=2) > 24
        bluish = (view[:, :, 2] - view[:, :, 0]) > 40  # the material's colour, shaded
        assert differs.mean() > 0.03, "only %.3f of the view is not background" % differs.mean()
        assert bluish.mean() > 0.02, "only %.3f of the view shows the mesh's colour" % bluish.mean()
        views.append(differs)
    assert (views[0] != views[1]).mean() > 0.01, "the player shows the same picture at frames 0 and 45"


def test_browser_peers_decode_the_same_frames(web_run):
    """The benchmark's peers (draco3d, meshoptimizer) decoded the sample's frames in the page
    (the speeds themselves go to bench/README.md: python3 web/bench.py)."""
    results, expected, _ = web_run
    b = results["checks"]["bench"]
    _, frames = sac.load(str(SAMPLE))
    assert b["draco"]["check"]["points"] == frames.shape[1] and b["draco"]["check"]["faces"] == 5912
    assert b["draco"]["check"]["maxIndex"] == frames.shape[1] - 1
    # Draco reorders vertices: its first decoded vertex is some vertex of frame 0, to 12 bits
    d = np.abs(frames[0] - np.array(b["draco"]["check"]["firstPositions"])).max(axis=1).min()
    assert d < 2.0 * np.ptp(frames[0], axis=0).max() / 4095
    # meshoptimizer keeps the order: the last frame's first vertex, to 16 bits on the frames' box
    peers = frames[:10]
    assert np.abs(peers[-1][0] - np.array(b["meshopt"]["lastPosition"])).max() < 2.0 * np.ptp(peers, axis=(0, 1)).max() / 65535
    for k in ("sac_plain", "draco", "meshopt"):
        assert b[k]["frameMs"] > 0


def test_npm_pack_holds_the_module(tmp_path):
    subprocess.run(["bash", str(WEB / "build.sh")], check=True, timeout=600, stdout=subprocess.DEVNULL)
    proc = subprocess.run(["npm", "pack", "--json", "--pack-destination", str(tmp_path)], cwd=WEB, capture_output=True,
                          text=True, timeout=120, check=True)
    info = json.loads(proc.stdout)[0]
    files = {f["path"] for f in info["files"]}
    need = {"package.json", "sac_decoder.js", "sac_loader.js", "sac_worker.js", "README.md"} | {
        "dist/sac_decoder_%s.%s" % (b, e) for b in BUILDS for e in ("js", "wasm")}
    assert need <= files, "missing from the package: %s" % sorted(need - files)
    assert not [f for f in files if f.startswith(("node_modules/", "test/"))]
    assert info["version"] == sac.__version__, "web/package.json says %s, libsac is %s: update it" % (info["version"], sac.__version__)
    assert (tmp_path / info["filename"]).stat().st_size > 50000
