// sac_decoder.js - libsac's decoder (the predictive mode) as WebAssembly, as an ES module.
//
//   import { SacDecoder } from './sac_decoder.js';
//   await SacDecoder.ready;                       // loads dist/sac_decoder_plain.wasm
//   const stream = SacDecoder.open(arrayBuffer);  // a .sac stream (ArrayBuffer or typed array)
//   const faces = stream.faces();                 // Uint32Array, 3 per triangle
//   const pos = stream.decodeFrame(i, out);       // Float32Array, 3 per vertex (out optional)
//   stream.close();                               // frees the decoder's WebAssembly memory
//
// Errors are thrown as SacError: .errorName is the C enum's name ("SAC_ERROR_CORRUPT_STREAM"),
// .code its value, .message "<name>: <libsac's message>". The decoder-only build refuses
// paper-mode streams with SAC_ERROR_UNSUPPORTED. Browsers and web workers only (the module
// fetches its .wasm from dist/ beside this file, or from the baseUrl given to createSacDecoder).

/** A libsac error: errorName (e.g. "SAC_ERROR_CORRUPT_STREAM"), code (its value), message. */
export class SacError extends Error {
  constructor(code, errorName, detail) {
    super(detail ? `${errorName}: ${detail}` : errorName);
    this.name = 'SacError';
    this.code = code;
    this.errorName = errorName;
    this.detail = detail;
  }
}

// A module using one SIMD128 instruction (i8x16.splat): valid where the browser has SIMD.
const SIMD_PROBE = new Uint8Array([0, 97, 115, 109, 1, 0, 0, 0, 1, 5, 1, 96, 0, 1, 123, 3, 2, 1, 0,
  10, 8, 1, 6, 0, 65, 0, 253, 15, 11]);

/** true if this browser runs WebAssembly SIMD128 (which the optional SIMD build needs). */
export function simdSupported() {
  try {
    return typeof WebAssembly === 'object' && WebAssembly.validate(SIMD_PROBE);
  } catch (e) {
    return false;
  }
}

const INFO_FIELDS = ['vertexCount', 'triangleCount', 'frameCount', 'mode', 'versionMajor', 'versionMinor',
  'gop', 'iframePeriod', 'componentCount', 'byteLength', 'temporalFilter', 'gridStep'];
const MSG_SIZE = 1024;
const utf8 = new TextDecoder();

function cString(M, ptr) {
  const heap = M.HEAPU8;
  let end = ptr;
  while (heap[end] !== 0) end++;
  return utf8.decode(heap.subarray(ptr, end));
}

function asBytes(data) {
  if (data instanceof ArrayBuffer) return new Uint8Array(data);
  if (ArrayBuffer.isView(data)) return new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
  throw new TypeError('SacDecoder.open: expected an ArrayBuffer or a typed array, got ' + typeof data);
}

/** One open .sac stream. Not thread-safe (one stream: one caller at a time); close() frees it. */
export class SacStream {
  constructor(lib, dec) {
    this._lib = lib;
    this._dec = dec;
    const M = lib.M;
    const out = M._malloc(8 * INFO_FIELDS.length);
    try {
      lib.check(M._sacweb_info(dec, out, INFO_FIELDS.length), dec, 'info');
      const vals = M.HEAPF64.subarray(out >> 3, (out >> 3) + INFO_FIELDS.length);
      const info = {};
      INFO_FIELDS.forEach((k, j) => { info[k] = vals[j]; });
      info.mode = info.mode === 1 ? 'predictive' : 'paper';
      info.temporalFilter = info.temporalFilter > 0;
      this.info = info;
    } finally {
      M._free(out);
    }
    this.vertexCount = this.info.vertexCount;
    this.triangleCount = this.info.triangleCount;
    this.frameCount = this.info.frameCount;
    this._frame = M._malloc(12 * this.vertexCount);
    if (!this._frame) throw new SacError(2, 'SAC_ERROR_OUT_OF_MEMORY', 'the frame buffer');
  }

  _live() {
    if (!this._dec) throw new Error('SacStream: used after close()');
    return this._lib.M;
  }

  /** The connectivity: a Uint32Array of 3 x triangleCount vertex indices (out, if given, must fit). */
  faces(out) {
    const M = this._live();
    const n = 3 * this.triangleCount;
    if (out && out.length < n) throw new RangeError(`faces: out holds ${out.length} entries, ${n} needed`);
    const ptr = M._malloc(4 * n);
    try {
      this._lib.check(M._sac_decoder_faces(this._dec, ptr, n), this._dec, 'faces');
      const dst = out || new Uint32Array(n);
      dst.set(M.HEAPU32.subarray(ptr >> 2, (ptr >> 2) + n));
      return dst;
    } finally {
      M._free(ptr);
    }
  }

  /** Whether the frames go through the stream's output post-filter (true, the default). false:
   * the frames as decoded, faster and rougher; switchable at any frame (the filter is never a
   * reference, so nothing drifts). */
  get postfilter() {
    return this._postfilter !== false;
  }

  set postfilter(on) {
    if (typeof on !== 'boolean') throw new TypeError(`postfilter must be true or false, got ${on}`);
    const M = this._live();
    this._lib.check(M._sac_decoder_set_postfilter(this._dec, on ? 1 : 0), this._dec, 'postfilter');
    this._postfilter = on;
  }

  /** The index of the frame the next next() returns. */
  get position() {
    return this._live()._sac_decoder_position(this._dec) >>> 0;
  }

  /** Makes frame the next one returned (decoding restarts at the random-access frame before it). */
  seek(frame) {
    const M = this._live();
    this._checkFrame(frame);
    this._lib.check(M._sac_decoder_seek(this._dec, frame), this._dec, 'seek');
  }

  /** Decodes the next frame into out (a Float32Array of >= 3 x vertexCount; new if omitted). */
  next(out) {
    const M = this._live();
    const n = 3 * this.vertexCount;
    if (out && out.length < n) throw new RangeError(`decode: out holds ${out.length} floats, ${n} needed`);
    this._lib.check(M._sac_decoder_next_frame(this._dec, this._frame, n), this._dec, 'decode');
    const dst = out || new Float32Array(n);
    dst.set(M.HEAPF32.subarray(this._frame >> 2, (this._frame >> 2) + n));
    return dst;
  }

  /** Decodes frame i into out (seeking only when i is not the next frame). */
  decodeFrame(i, out) {
    this._checkFrame(i);
    if (this.position !== i) this.seek(i);
    return this.next(out);
  }

  /** Decodes count frames from first into out (count x 3 x vertexCount floats, frame-major). */
  decodeRange(first, count, out) {
    const n = 3 * this.vertexCount;
    if (!Number.isInteger(count) || count < 0 || first + count > this.frameCount)
      throw new RangeError(`decodeRange: frames ${first}..${first + count - 1} are not all in 0..${this.frameCount - 1}`);
    const dst = out || new Float32Array(count * n);
    if (dst.length < count * n) throw new RangeError(`decodeRange: out holds ${dst.length} floats, ${count * n} needed`);
    for (let k = 0; k < count; k++) this.decodeFrame(first + k, dst.subarray(k * n, (k + 1) * n));
    return dst;
  }

  _checkFrame(i) {
    if (!Number.isInteger(i) || i < 0 || i >= this.frameCount)
      throw new RangeError(`frame ${i} is not in 0..${this.frameCount - 1}`);
  }

  /** Frees the decoder; the stream is unusable afterwards. Idempotent. */
  close() {
    if (!this._dec) return;
    const M = this._lib.M;
    M._sac_decoder_destroy(this._dec);
    M._free(this._frame);
    this._dec = 0;
    this._frame = 0;
  }
}

class Library {
  constructor(M, simd) {
    this.M = M;
    this.simd = simd;
    this.msg = M._malloc(MSG_SIZE);
    const pctx = M._malloc(4);
    try {
      const err = M._sacweb_context_create(pctx, this.msg, MSG_SIZE);
      if (err) throw new SacError(err, cString(M, M._sac_error_name(err)), cString(M, this.msg) || 'sac_context_create');
      this.ctx = M.HEAPU32[pctx >> 2];
    } finally {
      M._free(pctx);
    }
    this.version = cString(M, M._sac_version_string());
  }

  // Throws the SacError for err (non-zero), with the decoder's (or, without one, the context's) message.
  check(err, dec, what) {
    if (err === 0) return;
    const M = this.M;
    const name = cString(M, M._sac_error_name(err));
    if (dec) M._sac_decoder_last_error(dec, this.msg, MSG_SIZE);
    else M._sac_context_last_error(this.ctx, this.msg, MSG_SIZE);
    const detail = cString(M, this.msg);
    throw new SacError(err, name, detail || what);
  }

  open(data) {
    const M = this.M;
    const bytes = asBytes(data);
    const buf = M._malloc(Math.max(1, bytes.length));
    const pdec = M._malloc(4);
    try {
      if (!buf || !pdec) throw new SacError(2, 'SAC_ERROR_OUT_OF_MEMORY', 'the stream copy');
      M.HEAPU8.set(bytes, buf);
      this.check(M._sac_decoder_create(this.ctx, buf, bytes.length, pdec), 0, 'open');
      return new SacStream(this, M.HEAPU32[pdec >> 2]);
    } finally {
      M._free(pdec);
      M._free(buf);  // the decoder keeps its own copy
    }
  }
}

/**
 * A decoder object with its own WebAssembly instance.
 * options.simd: true loads the -msimd128 build (dist/sac_decoder_simd.*, made by
 * `build.sh --simd`; no faster than the default plain build beyond the noise, bench/README.md);
 * options.baseUrl: the folder holding sac_decoder_*.{js,wasm} (default: ./dist/ beside this file).
 * Returns { ready, open, simd, version }: await ready before open().
 */
export function createSacDecoder(options = {}) {
  let lib = null;
  const simd = !!options.simd;
  if (simd && !simdSupported()) throw new Error('createSacDecoder: this browser has no WebAssembly SIMD128');
  const base = new URL(options.baseUrl || './dist/', import.meta.url);
  const name = simd ? 'sac_decoder_simd' : 'sac_decoder_plain';
  const ready = import(new URL(name + '.js', base).href).then(async (mod) => {
    const M = await mod.default({ locateFile: (file) => new URL(file, base).href });
    lib = new Library(M, simd);
  });
  return {
    ready,
    get simd() { return simd; },
    get version() { return lib ? lib.version : undefined; },
    /** Opens a .sac stream (ArrayBuffer or typed array; copied). Throws SacError for a bad stream. */
    open(data) {
      if (!lib) throw new Error('SacDecoder: await SacDecoder.ready before open()');
      return lib.open(data);
    },
  };
}

let shared = null;
/** The default decoder (the plain build), loaded on first use of .ready. */
export const SacDecoder = {
  get ready() { shared = shared || createSacDecoder(); return shared.ready; },
  get simd() { return false; },
  get version() { return shared ? shared.version : undefined; },
  open(data) {
    if (!shared) throw new Error('SacDecoder: await SacDecoder.ready before open()');
    return shared.open(data);
  },
};

export default SacDecoder;
