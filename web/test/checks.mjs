// checks.mjs - what the browser tests measure in the page (run_browser.mjs calls runChecks):
// every stream of the manifest decoded by each build it names (plain, simd), each frame's SHA-256,
// random access and ranges, the errors thrown; the three.js loader's geometry; and, when asked,
// the decode speed against draco3d's and meshoptimizer's WebAssembly decoders on the same frames.
// It reports only; tests/python/test_web.py compares the hashes with sac.decode's.
import { createSacDecoder } from '../sac_decoder.js';
import { SacLoader } from '../sac_loader.js';
import { MeshoptDecoder } from '/node_modules/meshoptimizer/meshopt_decoder.mjs';

async function sha256(view) {
  const bytes = new Uint8Array(view.buffer, view.byteOffset, view.byteLength);
  const d = new Uint8Array(await crypto.subtle.digest('SHA-256', bytes));
  return Array.from(d, (b) => b.toString(16).padStart(2, '0')).join('');
}

async function fetchBytes(url) {
  const r = await fetch(url);
  if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
  return new Uint8Array(await r.arrayBuffer());
}

function errInfo(e) {
  return { type: e && e.constructor ? e.constructor.name : typeof e, errorName: e && e.errorName, code: e && e.code,
    message: String(e && e.message || e) };
}

// Everything one build gives for one stream; an error ends the part it happens in.
async function checkStream(dec, bytes) {
  let s;
  try {
    s = dec.open(bytes);
  } catch (e) {
    return { openError: errInfo(e) };
  }
  const r = { info: s.info, faces: await sha256(s.faces()), frames: [] };
  const n = s.frameCount;
  const out = new Float32Array(3 * s.vertexCount);
  try {
    for (let i = 0; i < n; i++) {
      s.next(out);
      r.frames.push(await sha256(out));
    }
  } catch (e) {
    r.frameError = Object.assign(errInfo(e), { at: r.frames.length });
  }
  if (!r.frameError) {
    try {
      // after the last frame: END_OF_STREAM
      s.next(out);
      r.afterEnd = 'no error';
    } catch (e) {
      r.afterEnd = errInfo(e);
    }
    // random access (seeks back, forth, to the start: each restarts at a random-access frame)
    // and a range from the frame after the last seek's
    const order = [...new Set([n - 1, Math.floor(n / 2), Math.floor(n / 3), 0])];
    r.seeks = {};
    for (const i of order) r.seeks[i] = await sha256(s.decodeFrame(i));
    const k = Math.min(5, n - 1);
    const first = 1;
    const range = s.decodeRange(first, k);
    r.range = { first, hashes: [] };
    const m = 3 * s.vertexCount;
    for (let j = 0; j < k; j++) r.range.hashes.push(await sha256(range.subarray(j * m, (j + 1) * m)));
    try {
      s.decodeFrame(n);
      r.outOfRange = 'no error';
    } catch (e) {
      r.outOfRange = errInfo(e);
    }
    // the frames as decoded (no output post-filter), from the start
    s.postfilter = false;
    r.unfiltered = [];
    for (let i = 0; i < n; i++) r.unfiltered.push(await sha256(s.decodeFrame(i)));
    try {
      s.postfilter = 1;
      r.postfilterArg = 'no error';
    } catch (e) {
      r.postfilterArg = errInfo(e);
    }
  }
  s.close();
  return r;
}

// The three.js loader on one stream: the position attribute at the given frames, the normals.
async function checkLoader(dec, bytes, frames) {
  const anim = await new SacLoader(undefined, { decoder: dec, fps: 30 }).parse(bytes.slice().buffer);
  const r = { frameCount: anim.frameCount, index: await sha256(anim.geometry.index.array), positions: {}, normals: {} };
  for (const f of frames) {
    anim.setFrame(f);
    r.positions[f] = await sha256(anim.geometry.attributes.position.array);
    const nrm = anim.geometry.attributes.normal.array;
    let bad = 0;
    for (let v = 0; v < nrm.length; v += 3) {
      const len = Math.hypot(nrm[v], nrm[v + 1], nrm[v + 2]);
      if (!(Math.abs(len - 1) < 1e-3)) bad++;
    }
    r.normals[f] = { nonUnit: bad, hash: await sha256(nrm) };
  }
  anim.update(anim.duration + 1.5 / anim.fps);  // loops: frame 1
  r.afterLoop = anim.frame;
  anim.dispose();
  return r;
}

const median = (a) => { const b = [...a].sort((x, y) => x - y); return b[b.length >> 1]; };

// Decode speed per frame, same frames, same page, the decoders taking turns in each repeat,
// in alternating order (a busy machine then slows them alike): libsac (open, then every frame in order), draco3d
// (each frame a complete mesh: positions and triangles out, as three.js's DRACOLoader takes
// them), meshoptimizer (each frame's vertex buffer, then dequantized to float32).
async function bench(decs, sacBytes, peers, repeats) {
  const runs = {};
  for (const [name, dec] of Object.entries(decs)) {
    const r = { open: [], frame: [], bytes: sacBytes.length };
    r.run = () => {
      const t0 = performance.now();
      const s = dec.open(sacBytes);
      const t1 = performance.now();
      const out = new Float32Array(3 * s.vertexCount);
      for (let i = 0; i < s.frameCount; i++) s.next(out);
      const t2 = performance.now();
      r.open.push(t1 - t0);
      r.frame.push((t2 - t1) / s.frameCount);
      s.close();
    };
    runs['sac_' + name] = r;
  }
  if (peers.draco) {
    const wasmBinary = await fetchBytes('/node_modules/draco3d/draco_decoder.wasm');
    const draco = await window.DracoDecoderModule({ wasmBinary: wasmBinary.buffer });
    const files = await Promise.all(peers.draco.files.map((f) => fetchBytes(f)));
    const decoder = new draco.Decoder();
    const r = { frame: [], bytes: peers.draco.bytes, bits: peers.draco.bits, check: null };
    r.run = () => {
      const t0 = performance.now();
      for (const data of files) {
        const mesh = new draco.Mesh();
        const status = decoder.DecodeArrayToMesh(data, data.byteLength, mesh);
        if (!status.ok()) throw new Error('draco3d: ' + status.error_msg());
        const np = mesh.num_points(), nf = mesh.num_faces();
        const attr = decoder.GetAttribute(mesh, decoder.GetAttributeId(mesh, draco.POSITION));
        const pbytes = np * 12, ibytes = nf * 12;
        const pp = draco._malloc(pbytes), ip = draco._malloc(ibytes);
        decoder.GetAttributeDataArrayForAllPoints(mesh, attr, draco.DT_FLOAT32, pbytes, pp);
        decoder.GetTrianglesUInt32Array(mesh, ibytes, ip);
        const pos = new Float32Array(draco.HEAPF32.buffer, pp, np * 3).slice();
        const idx = new Uint32Array(draco.HEAPF32.buffer, ip, nf * 3).slice();
        draco._free(pp); draco._free(ip);
        draco.destroy(mesh);
        if (!r.check) r.check = { points: np, faces: nf, firstPositions: Array.from(pos.subarray(0, 3)), maxIndex: idx.reduce((a, b) => Math.max(a, b), 0) };
      }
      r.frame.push((performance.now() - t0) / files.length);
    };
    runs.draco = r;
  }
  if (peers.meshopt) {
    await MeshoptDecoder.ready;
    const files = await Promise.all(peers.meshopt.files.map((f) => fetchBytes(f)));
    const nv = peers.meshopt.nverts, lo = peers.meshopt.lo, sc = peers.meshopt.scale / 65535;
    const q = new Uint16Array(4 * nv), out = new Float32Array(3 * nv);
    const qb = new Uint8Array(q.buffer);
    const r = { frame: [], bytes: peers.meshopt.bytes };
    r.run = () => {
      const t0 = performance.now();
      for (const data of files) {
        MeshoptDecoder.decodeVertexBuffer(qb, nv, 8, data);
        for (let v = 0; v < nv; v++) {
          out[3 * v] = lo[0] + q[4 * v] * sc;
          out[3 * v + 1] = lo[1] + q[4 * v + 1] * sc;
          out[3 * v + 2] = lo[2] + q[4 * v + 2] * sc;
        }
      }
      r.frame.push((performance.now() - t0) / files.length);
      r.lastPosition = Array.from(out.subarray(0, 3));
    };
    runs.meshopt = r;
  }
  const order = Object.values(runs);
  for (let k = 0; k < repeats; k++) for (const r of (k % 2 ? [...order].reverse() : order)) r.run();
  const res = { repeats };
  for (const [name, r] of Object.entries(runs)) {
    const { run, open, frame, ...rest } = r;
    res[name] = Object.assign(rest, { frameMs: median(frame), frameMsMin: Math.min(...frame), frameMsAll: frame },
      open ? { openMs: median(open) } : {});
  }
  return res;
}

function thrown(f) {
  try {
    f();
    return 'no error';
  } catch (e) {
    return errInfo(e);
  }
}

async function apiErrors(dec, bytes) {
  const s = dec.open(bytes);
  const n = s.frameCount;
  const r = {
    openString: thrown(() => dec.open('clip.sac')),
    openNumber: thrown(() => dec.open(42)),
    outTooSmall: thrown(() => s.decodeFrame(0, new Float32Array(3))),
    facesTooSmall: thrown(() => s.faces(new Uint32Array(3))),
    negativeFrame: thrown(() => s.decodeFrame(-1)),
    fractionalFrame: thrown(() => s.seek(1.5)),
    rangePastEnd: thrown(() => s.decodeRange(n - 2, 3)),
  };
  r.stillDecodes = await sha256(s.decodeFrame(0));
  s.close();
  r.afterClose = thrown(() => s.next());
  r.closeTwice = thrown(() => s.close());
  return r;
}

export async function runChecks(manifestUrl, benchOptions) {
  const manifest = await (await fetch(manifestUrl)).json();
  const results = { manifest, builds: {} };
  const decs = {};
  for (const build of manifest.builds) {
    const dec = createSacDecoder({ simd: build === 'simd' });
    await dec.ready;
    decs[build] = dec;
    const b = { simd: dec.simd, version: dec.version, streams: {} };
    for (const st of manifest.streams) b.streams[st.name] = await checkStream(dec, await fetchBytes('/data/' + st.file));
    results.builds[build] = b;
  }
  // the page is still usable after the damaged streams: decode the first stream's frame 0 again
  const first = manifest.streams[0];
  const s = decs[manifest.builds[0]].open(await fetchBytes('/data/' + first.file));
  results.afterErrors = await sha256(s.decodeFrame(0));
  s.close();
  // the API's own argument checks (each entry: what was thrown)
  results.apiErrors = await apiErrors(decs[manifest.builds[0]], await fetchBytes('/data/' + first.file));
  if (manifest.loader) {
    const bytes = await fetchBytes('/data/' + manifest.loader.file);
    results.loader = await checkLoader(decs[manifest.builds[0]], bytes, manifest.loader.frames);
  }
  if (benchOptions && benchOptions.sac) {
    results.bench = await bench(decs, await fetchBytes('/data/' + benchOptions.sac), benchOptions, benchOptions.repeats);
  }
  results.simdSupported = (await import('../sac_decoder.js')).simdSupported();
  return results;
}
