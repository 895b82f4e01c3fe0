// sac_loader.js - a three.js loader for .sac mesh animations (libsac's decoder as WebAssembly).
//
//   import { SacLoader } from './sac_loader.js';
//   const anim = await new SacLoader().loadAsync('clip.sac');   // a SacAnimation
//   scene.add(new THREE.Mesh(anim.geometry, material));
//   renderer.setAnimationLoop((ms) => { anim.update(ms / 1000); renderer.render(scene, camera); });
//
// The geometry is built from frame 0 (indexed, positions and vertex normals); update(t) /
// setFrame(i) decode a frame into the position attribute and recompute the normals. A .sac
// stream has no frame rate: pass it (options.fps, default 30).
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
