// sac_worker.js - a module worker that decodes a .sac stream for SacPrefetch (sac_loader.js),
// off the page's thread. Messages in: {type: 'open', bytes}, {type: 'frame', frame, gen, buffer}
// (buffer: an ArrayBuffer of 12 x vertexCount bytes, transferred). Out: {type: 'opened', info,
// faces}, {type: 'frame', frame, gen, buffer} (buffer transferred back, holding the frame) or
// {type: 'error', frame, gen, buffer, errorName, code, message} (buffer back, unchanged).
import { createSacDecoder } from './sac_decoder.js';

const decoder = createSacDecoder();
let stream = null;

self.onmessage = async ({ data: m }) => {
  try {
    await decoder.ready;
    if (m.type === 'open') {
      if (stream) stream.close();
      stream = decoder.open(m.bytes);
      self.postMessage({ type: 'opened', info: stream.info, faces: stream.faces() });
    } else if (m.type === 'frame') {
      stream.decodeFrame(m.frame, new Float32Array(m.buffer));
      self.postMessage({ type: 'frame', frame: m.frame, gen: m.gen, buffer: m.buffer }, [m.buffer]);
    }
  } catch (e) {
    const back = m.buffer ? [m.buffer] : [];
    self.postMessage({ type: 'error', frame: m.frame, gen: m.gen, buffer: m.buffer, errorName: e.errorName,
      code: e.code, message: String(e.message || e) }, back);
  }
};
