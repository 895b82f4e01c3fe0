// sac_loader.js - a three.js loader for .sac mesh animations (libsac's decoder as WebAssembly).
//
//   import { SacLoader } from './sac_loader.js';
//   const anim = await new SacLoader().loadAsync('clip.sac');   // a SacAnimation
//   scene.add(new THREE.Mesh(anim.geometry, material));
//   renderer.setAnimationLoop((ms) => { anim.update(ms / 1000); renderer.render(scene, camera); });
//
// The geometry is built from frame 0 (indexed, positions and vertex normals); update(t) /
// setFrame(i) decode a frame into the position attribute and recompute the normals. A .sac
// stream has no frame rate: pass it (options.fps, default 30). SacPrefetch decodes ahead in a
// worker (sac_worker.js) for playback that must not wait on a group's decode; showPositions()
// puts its frames on the geometry (examples/player.html does both).
import { BufferAttribute, BufferGeometry, DynamicDrawUsage, FileLoader, Loader } from 'three';
import { SacDecoder } from './sac_decoder.js';

/** One decoded animation: a BufferGeometry whose positions follow the current frame. */
export class SacAnimation {
  /** stream: an open SacStream (owned by the animation from now on); fps > 0. */
  constructor(stream, fps = 30) {
    if (!(fps > 0)) throw new RangeError(`SacAnimation: fps must be > 0, got ${fps}`);
    this.stream = stream;
    this.fps = fps;
    this.frameCount = stream.frameCount;
    this.duration = this.frameCount / fps;
    this.frame = -1;
    const geometry = new BufferGeometry();
    const faces = stream.faces();
    geometry.setIndex(new BufferAttribute(faces, 1));
    const position = new BufferAttribute(new Float32Array(3 * stream.vertexCount), 3);
    position.setUsage(DynamicDrawUsage);
    geometry.setAttribute('position', position);
    this.geometry = geometry;
    this.setFrame(0);
  }

  /** Shows frame i (0 <= i < frameCount): decodes it, synchronously (the first frame of a
   * group decodes the whole group; a frame out of order seeks, from a random-access frame). */
  setFrame(i) {
    if (i === this.frame) return;
    const position = this.geometry.attributes.position;
    this.stream.decodeFrame(i, position.array);
    position.needsUpdate = true;
    this.geometry.computeVertexNormals();
    this.geometry.computeBoundingSphere();
    this.frame = i;
  }

  /** Shows frame i from positions decoded elsewhere (SacPrefetch.take): copied, normals recomputed. */
  showPositions(i, positions) {
    const position = this.geometry.attributes.position;
    position.array.set(positions.subarray(0, position.array.length));
    position.needsUpdate = true;
    this.geometry.computeVertexNormals();
    this.geometry.computeBoundingSphere();
    this.frame = i;
  }

  /** Shows the frame at time t seconds (looping): frame floor(t * fps) mod frameCount. */
  update(t) {
    const i = Math.floor(t * this.fps) % this.frameCount;
    this.setFrame(i < 0 ? i + this.frameCount : i);
  }

  /** Frees the decoder and the geometry's GPU buffers. */
  dispose() {
    this.stream.close();
    this.geometry.dispose();
  }
}

/**
 * Decodes a stream ahead, in order and looping, in a module worker (sac_worker.js), so that
 * playback never waits on a group's decode (nor seeks: a player that falls behind shows the
 * frames as they come). bytes: the .sac stream (copied to the worker);
 * options.ahead: frames decoded ahead (buffers of 12 x vertexCount bytes each; default 12).
 * await ready (rejects with the worker's error) before start().
 */
export class SacPrefetch {
  constructor(bytes, options = {}) {
    this.ahead = options.ahead || 12;
    this.worker = new Worker(options.workerUrl || new URL('./sac_worker.js', import.meta.url), { type: 'module' });
    this.gen = 0;
    this.queue = [];    // decoded frames of the current generation, in request order: {frame, positions}
    this.pending = 0;   // requests of the current generation in flight
    this.next = 0;      // the next frame to request
    this.pool = [];
    this.error = null;
    this.ready = new Promise((resolve, reject) => {
      this.worker.onmessage = ({ data: m }) => {
        if (m.type === 'opened') {
          this.frameCount = m.info.frameCount;
          for (let k = 0; k < this.ahead; k++) this.pool.push(new ArrayBuffer(12 * m.info.vertexCount));
          resolve(m);
        } else if (m.type === 'frame' || m.type === 'error') {
          if (m.type === 'error') {
            const e = new Error(m.message);
            Object.assign(e, { name: 'SacError', errorName: m.errorName, code: m.code });
            if (m.frame === undefined) { reject(e); return; }
            if (m.gen === this.gen) this.error = e;
          }
          if (m.gen !== this.gen) { this.pool.push(m.buffer); return; }  // asked before a restart
          this.pending--;
          if (m.type === 'frame') this.queue.push({ frame: m.frame, positions: new Float32Array(m.buffer) });
          else this.pool.push(m.buffer);
          this._pump();
        }
      };
      this.worker.onerror = (e) => reject(new Error('sac_worker.js: ' + (e.message || 'failed to start')));
    });
    const copy = new Uint8Array(bytes.byteLength);
    copy.set(bytes instanceof ArrayBuffer ? new Uint8Array(bytes) : new Uint8Array(bytes.buffer, bytes.byteOffset, bytes.byteLength));
    this.worker.postMessage({ type: 'open', bytes: copy.buffer }, [copy.buffer]);
  }

  /** Asks for frames from first on (dropping what was asked before). */
  start(first) {
    this.gen++;
    for (const q of this.queue) this.pool.push(q.positions.buffer);
    this.queue = [];
    this.pending = 0;
    this.error = null;
    this.next = first % this.frameCount;
    this._pump();
  }

  _pump() {
    while (this.pool.length && !this.error) {
      const buffer = this.pool.pop();
      this.worker.postMessage({ type: 'frame', frame: this.next, gen: this.gen, buffer }, [buffer]);
      this.pending++;
      this.next = (this.next + 1) % this.frameCount;
    }
  }

  /** The latest decoded frame not after frame i in the order asked (those before it are
   * dropped) as {frame, positions}, or null (none yet, or i is before them all); give
   * positions back with release() once copied. Throws the worker's decode error. */
  takeUpTo(i) {
    if (this.error) throw this.error;
    if (!this.queue.length) return null;
    const n = this.frameCount;
    const d = (i - this.queue[0].frame + n) % n;  // how far i is past the first decoded frame
    if (d > n / 2) return null;                    // i is before it
    const k = Math.min(d, this.queue.length - 1);
    for (const q of this.queue.splice(0, k)) this.pool.push(q.positions.buffer);
    return this.queue.shift();
  }

  release(positions) {
    this.pool.push(positions.buffer);
    this._pump();
  }

  terminate() {
    this.worker.terminate();
  }
}

/** A three.js Loader: load(url, onLoad) / loadAsync(url) give a SacAnimation. */
export class SacLoader extends Loader {
  /** options.fps: the animation's frame rate (default 30); options.decoder: a createSacDecoder()
   * object (default: the shared SacDecoder). */
  constructor(manager, options = {}) {
    super(manager);
    this.fps = options.fps || 30;
    this.decoder = options.decoder || SacDecoder;
  }

  load(url, onLoad, onProgress, onError) {
    const loader = new FileLoader(this.manager);
    loader.setPath(this.path);
    loader.setResponseType('arraybuffer');
    loader.setRequestHeader(this.requestHeader);
    loader.setWithCredentials(this.withCredentials);
    loader.load(url, (data) => {
      this.parse(data).then(onLoad, (e) => {
        if (onError) onError(e); else console.error(e);
        this.manager.itemError(url);
      });
    }, onProgress, onError);
  }

  /** An ArrayBuffer holding a .sac stream -> Promise<SacAnimation> (rejects with SacError). */
  async parse(data) {
    await this.decoder.ready;
    return new SacAnimation(this.decoder.open(data), this.fps);
  }
}
