// encode_peers.mjs - the peers' streams for the in-page benchmark, encoded in node:
// Draco (draco3d's encoder: one complete mesh per frame, Edgebreaker, speed 0 = compression
// level 10, positions quantized to `bits`) and meshoptimizer's vertex codec (positions
// quantized to 16 bits on the animation's bounding box, 8-byte vertices; connectivity once).
// Input: frames (Float32Array, nframes x nverts x 3), faces (Uint32Array). Output files go to
// dir as draco_<i>.drc and meshopt_<i>.bin; returns their names and the quantization.
import fs from 'node:fs';
import path from 'node:path';
import { createRequire } from 'node:module';

const require = createRequire(import.meta.url);

export async function encodeDraco(frames, faces, nverts, nframes, bits, dir) {
  const draco3d = require('draco3d');
  const enc = await draco3d.createEncoderModule({});
  const files = [];
  let bytes = 0;
  for (let f = 0; f < nframes; f++) {
    const encoder = new enc.Encoder();
    const builder = new enc.MeshBuilder();
    const mesh = new enc.Mesh();
    builder.AddFacesToMesh(mesh, faces.length / 3, faces);
    builder.AddFloatAttributeToMesh(mesh, enc.POSITION, nverts, 3, frames.subarray(f * nverts * 3, (f + 1) * nverts * 3));
    encoder.SetSpeedOptions(0, 0);
    encoder.SetAttributeQuantization(enc.POSITION, bits);
    encoder.SetEncodingMethod(enc.MESH_EDGEBREAKER_ENCODING);
    const out = new enc.DracoInt8Array();
    const len = encoder.EncodeMeshToDracoBuffer(mesh, out);
    if (!(len > 0)) throw new Error(`draco3d: frame ${f} did not encode`);
    const data = new Uint8Array(len);
    for (let i = 0; i < len; i++) data[i] = out.GetValue(i) & 255;
    const name = `draco_${f}.drc`;
    fs.writeFileSync(path.join(dir, name), data);
    files.push(name);
    bytes += len;
    enc.destroy(out); enc.destroy(mesh); enc.destroy(builder); enc.destroy(encoder);
  }
  return { files, bytes, bits };
}

export async function encodeMeshopt(frames, nverts, nframes, dir) {
  const { MeshoptEncoder } = await import('meshoptimizer/encoder');
  await MeshoptEncoder.ready;
  const lo = [Infinity, Infinity, Infinity];
  const hi = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < frames.length; i++) {
    lo[i % 3] = Math.min(lo[i % 3], frames[i]);
    hi[i % 3] = Math.max(hi[i % 3], frames[i]);
  }
  const scale = Math.max(hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]) || 1;
  const files = [];
  let bytes = 0;
  const q = new Uint16Array(nverts * 4);
  for (let f = 0; f < nframes; f++) {
    for (let v = 0; v < nverts; v++)
      for (let c = 0; c < 3; c++)
        q[4 * v + c] = Math.round((frames[(f * nverts + v) * 3 + c] - lo[c]) / scale * 65535);
    const data = MeshoptEncoder.encodeVertexBuffer(new Uint8Array(q.buffer), nverts, 8);
    const name = `meshopt_${f}.bin`;
    fs.writeFileSync(path.join(dir, name), data);
    files.push(name);
    bytes += data.length;
  }
  return { files, bytes, lo, scale };
}
