"""Decode speed in the browser: libsac's WebAssembly decoder (plain and SIMD128 builds) against
draco3d's and meshoptimizer's WebAssembly decoders on the same frames, in the same page of
headless chromium (web/test/run_browser.mjs --bench), and the decoders' sizes (raw, gzip -9).
Prints a Markdown table for bench/README.md ("WebAssembly decoder"). After bash web/setup.sh:

    python3 web/bench.py [--repeats 31] [--input python/sac/data/cloth_vellum_drape.npz]
"""
import argparse
import gzip
import hashlib
import json
import os
import re
import pathlib
import subprocess
import sys
import tempfile
import time

import numpy as np

import sac

WEB = pathlib.Path(__file__).resolve().parent
ROOT = WEB.parent


def sizes(path):
    b = pathlib.Path(path).read_bytes()
    return len(b), len(gzip.compress(b, 9, mtime=0))


def meshopt_wasm(path):
    """The two WebAssembly modules meshopt_decoder.mjs carries as text ({"base": bytes, "simd": bytes}),
    unpacked as its own unpack() does."""
    src = pathlib.Path(path).read_text()
    table = [int(x) for x in re.search(r"wasmpack = new Uint8Array\(\[([^\]]*)\]", src).group(1).split(",") if x.strip()]
    out = {}
    for name in ("base", "simd"):
        body = re.search(r"var wasm_%s =((?:\s*'[^']*'\s*\+?)*)" % name, src).group(1)
        text = "".join(re.findall(r"'([^']*)'", body))
        vals = [c - 97 if c > 96 else c - 39 if c > 64 else c + 4 for c in text.encode()]
        res, i = bytearray(), 0
        while i < len(vals):
            if vals[i] < 60:
                res.append(table[vals[i]])
            else:
                res.append(((vals[i] - 60) * 64 + vals[i + 1]) & 255)
                i += 1
            i += 1
        assert res[:4] == b"\0asm", "meshopt_decoder.mjs: the %s module did not unpack" % name
        out[name] = bytes(res)
    return out


def native_frame_ms(data, repeats):
    """The C decoder through the Python binding on this machine (open once, every frame in order):
    (median, fastest) ms per frame."""
    try:  # one thread, as the WebAssembly module runs (libsac >= 0.10 has a thread pool)
        ctx = sac.Context("cpu", threads=1)
    except TypeError:
        ctx = sac.Context("cpu")
    best = []
    for _ in range(repeats):
        dec = sac.Decoder(data, context=ctx)
        out = np.empty((dec.nverts, 3), dtype=np.float32)
        t = time.perf_counter()
        for _ in range(dec.nframes):
            dec.next_frame(out)
        best.append((time.perf_counter() - t) / dec.nframes * 1e3)
        dec.close()
    return float(np.median(best)), float(np.min(best))


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--input", default=str(ROOT / "python" / "sac" / "data" / "cloth_vellum_drape.npz"))
    ap.add_argument("--repeats", type=int, default=31)
    ap.add_argument("--draco-bits", type=int, default=12)
    args = ap.parse_args()
    subprocess.run(["bash", str(WEB / "build.sh"), "--simd"], check=True, stdout=subprocess.DEVNULL)
    faces, frames = sac.load(args.input)
    data = sac.encode(faces, frames)
    with tempfile.TemporaryDirectory() as tmp:
        d = pathlib.Path(tmp) / "data"
        out = pathlib.Path(tmp) / "out"
        d.mkdir()
        (d / "clip.sac").write_bytes(data)
        (d / "frames.f32").write_bytes(np.ascontiguousarray(frames, dtype=np.float32).tobytes())
        (d / "faces.u32").write_bytes(np.ascontiguousarray(faces, dtype=np.uint32).tobytes())
        (d / "manifest.json").write_text(json.dumps({
            "builds": ["plain", "simd"], "streams": [{"name": "clip", "file": "clip.sac"}],
            "bench": {"sac": "clip.sac", "raw": "frames.f32", "faces": "faces.u32", "nverts": int(frames.shape[1]),
                      "nframes": int(frames.shape[0]), "draco_bits": args.draco_bits}}))
        subprocess.run(["node", str(WEB / "test" / "run_browser.mjs"), "--data", str(d), "--out", str(out),
                        "--bench", str(args.repeats), "--timeout", "600"], check=True)
        res = json.loads((out / "results.json").read_text())
    b = res["checks"]["bench"]
    t, n = frames.shape[:2]
    nm = WEB / "node_modules"
    print("%s: %d frames, %d vertices, %d triangles; %s; median of %d runs over all frames, the decoders "
          "taking turns; load average %.1f at the end" % (pathlib.Path(args.input).name, t, n, len(faces),
                                                          res["browser"], args.repeats, os.getloadavg()[0]))
    print()
    print("| decoder (WebAssembly, same page) | ms per frame, median | fastest run | frames per second (median) | stream bytes (all frames) |")
    print("|---|---:|---:|---:|---:|")
    for key, label in (("sac_plain", "libsac, plain build (the package's)"), ("sac_simd", "libsac, SIMD128 build (build.sh --simd)"),
                       ("draco", "draco3d %s (a mesh per frame, %d-bit positions, positions + triangles out)"
                        % (json.loads((nm / "draco3d" / "package.json").read_text())["version"], args.draco_bits)),
                       ("meshopt", "meshoptimizer %s (vertex codec, 16-bit positions, dequantized to float32)"
                        % json.loads((nm / "meshoptimizer" / "package.json").read_text())["version"])):
        r = b[key]
        print("| %s | %.3f | %.3f | %.0f | %d |" % (label, r["frameMs"], r["frameMsMin"], 1e3 / r["frameMs"], r["bytes"]))
    native = native_frame_ms(data, args.repeats)
    print("| libsac, native C, one thread (Python binding, for reference) | %.3f | %.3f | %.0f | %d |"
          % (native[0], native[1], 1e3 / native[0], len(data)))
    print()
    print("libsac open (frame 0's mesh, connectivity): %.2f ms (plain), %.2f ms (SIMD)"
          % (b["sac_plain"]["openMs"], b["sac_simd"]["openMs"]))
    expect = [hashlib.sha256(np.ascontiguousarray(f, dtype=np.float32).tobytes()).hexdigest() for f in sac.decode(data)[1]]
    builds = res["checks"]["builds"]
    print("every frame bit-identical to sac.decode's (SHA-256 per frame): plain %s, SIMD %s"
          % tuple(builds[k]["streams"]["clip"]["frames"] == expect for k in ("plain", "simd")))
    print()
    print("| decoder module | raw bytes | gzip -9 bytes |")
    print("|---|---:|---:|")
    for label, p in (("libsac sac_decoder_plain.wasm", WEB / "dist" / "sac_decoder_plain.wasm"),
                     ("libsac sac_decoder_simd.wasm", WEB / "dist" / "sac_decoder_simd.wasm"),
                     ("libsac sac_decoder_plain.js (emscripten glue)", WEB / "dist" / "sac_decoder_plain.js"),
                     ("libsac sac_decoder.js (the API)", WEB / "sac_decoder.js"),
                     ("draco3d draco_decoder.wasm", nm / "draco3d" / "draco_decoder.wasm"),
                     ("draco3d draco_decoder_nodejs.js (glue)", nm / "draco3d" / "draco_decoder_nodejs.js"),
                     ("meshoptimizer meshopt_decoder.mjs (both wasm builds inside)", nm / "meshoptimizer" / "meshopt_decoder.mjs")):
        print("| %s | %d | %d |" % ((label,) + sizes(p)))
    for name, blob in meshopt_wasm(nm / "meshoptimizer" / "meshopt_decoder.mjs").items():
        print("| meshoptimizer decoder .wasm, %s build (unpacked from the .mjs) | %d | %d |"
              % (name, len(blob), len(gzip.compress(blob, 9, mtime=0))))
    return 0


if __name__ == "__main__":
    sys.exit(main())
