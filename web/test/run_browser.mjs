// run_browser.mjs - drives Debian's headless chromium (puppeteer-core, nothing downloaded) over
// a static server on 127.0.0.1 and writes what the pages report to <out>/results.json, the
// player's screenshots to <out>/player_*.png. tests/python/test_web.py and web/bench.py run it
// and judge the results; this script only reports.
//
//   node web/test/run_browser.mjs --data DIR --out DIR [--bench N] [--timeout S]
//
// DIR holds manifest.json (written by the caller: the streams to check, see checks.mjs) and
// the files it names; they are served under /data/, web/ itself under /, the output folder
// under /out/. With --bench N (repeats), the manifest's "bench" entry names the sample's
// stream, its raw frames (float32) and faces (uint32): the peers' streams are encoded from
// them into <out>/peers/ first.
// Exit status: 0 when the pages ran to the end (whatever they found), 2 on a timeout, 1 on
// any other failure (the browser did not start, a page threw outside the checks).
import http from 'node:http';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import puppeteer from 'puppeteer-core';
import { encodeDraco, encodeMeshopt } from './encode_peers.mjs';

const webRoot = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..');
const args = { bench: '0', timeout: '120', chromium: process.env.CHROMIUM || '/usr/bin/chromium' };
for (let i = 2; i < process.argv.length; i += 2) args[process.argv[i].replace(/^--/, '')] = process.argv[i + 1];
if (!args.data || !args.out) {
  console.error('usage: node run_browser.mjs --data DIR --out DIR [--bench N] [--timeout S]');
  process.exit(1);
}
const dataRoot = path.resolve(args.data);
const outDir = path.resolve(args.out);
fs.mkdirSync(outDir, { recursive: true });

// The whole run is bounded: the browser and the server go with the process.
let browser = null;
const watchdog = setTimeout(async () => {
  console.error(`run_browser: timed out after ${args.timeout} s`);
  if (browser) browser.process()?.kill('SIGKILL');
  process.exit(2);
}, 1000 * Number(args.timeout));

const TYPES = { '.html': 'text/html', '.js': 'text/javascript', '.mjs': 'text/javascript', '.wasm': 'application/wasm',
  '.json': 'application/json', '.png': 'image/png', '.sac': 'application/octet-stream', '.drc': 'application/octet-stream',
  '.bin': 'application/octet-stream', '.css': 'text/css' };

// Serves web/ at / and the data folder at /data/; nothing outside them (no '..' escapes).
function serve(req, res) {
  const url = new URL(req.url, 'http://127.0.0.1');
  if (url.pathname === '/favicon.ico') { res.writeHead(204); res.end(); return; }
  let rel = decodeURIComponent(url.pathname);
  let root = webRoot;
  if (rel.startsWith('/data/')) { root = dataRoot; rel = rel.slice(5); }
  else if (rel.startsWith('/out/')) { root = outDir; rel = rel.slice(4); }
  const file = path.resolve(root, '.' + rel);
  if (!file.startsWith(root + path.sep) || !fs.existsSync(file) || !fs.statSync(file).isFile()) {
    res.writeHead(404, { 'Content-Type': 'text/plain' });
    res.end('not found: ' + url.pathname);
    return;
  }
  res.writeHead(200, { 'Content-Type': TYPES[path.extname(file)] || 'application/octet-stream', 'Cache-Control': 'no-store' });
  fs.createReadStream(file).pipe(res);
}

const server = http.createServer(serve);
await new Promise((resolve) => server.listen(0, '127.0.0.1', resolve));
const origin = `http://127.0.0.1:${server.address().port}`;

const results = { origin, console: [] };
let status = 0;
try {
  browser = await puppeteer.launch({
    executablePath: args.chromium,
    headless: true,
    // --no-sandbox: CI runs as root. SwiftShader gives WebGL without a GPU.
    args: ['--no-sandbox', '--disable-dev-shm-usage', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
      '--ignore-gpu-blocklist', '--no-first-run', '--disable-extensions', '--disable-background-networking'],
  });
  results.browser = await browser.version();
  const page = await browser.newPage();
  page.on('console', (m) => results.console.push(`${m.type()}: ${m.text()}`));
  page.on('pageerror', (e) => results.console.push(`pageerror: ${e.message}`));

  // 1. The decoder checks and the benchmark (checks.html runs checks.mjs on the manifest).
  const manifest = JSON.parse(fs.readFileSync(path.join(dataRoot, 'manifest.json'), 'utf8'));
  let bench = null;
  if (Number(args.bench) > 0 && manifest.bench) {
    const b = manifest.bench;
    const raw = fs.readFileSync(path.join(dataRoot, b.raw));
    const frames = new Float32Array(raw.buffer, raw.byteOffset, raw.length / 4);
    const fr = fs.readFileSync(path.join(dataRoot, b.faces));
    const faces = new Uint32Array(fr.buffer.slice(fr.byteOffset, fr.byteOffset + fr.length));
    const peerDir = path.join(outDir, 'peers');
    fs.mkdirSync(peerDir, { recursive: true });
    const draco = await encodeDraco(frames, faces, b.nverts, b.nframes, b.draco_bits, peerDir);
    const meshopt = await encodeMeshopt(frames, b.nverts, b.nframes, peerDir);
    draco.files = draco.files.map((f) => '/out/peers/' + f);
    meshopt.files = meshopt.files.map((f) => '/out/peers/' + f);
    bench = { sac: b.sac, repeats: Number(args.bench), draco, meshopt: Object.assign(meshopt, { nverts: b.nverts }) };
  }
  await page.goto(`${origin}/test/checks.html`, { waitUntil: 'load' });
  await page.waitForFunction(() => typeof window.runChecks === 'function', { timeout: 20000 });
  results.checks = await page.evaluate(async (bench) => window.runChecks('/data/manifest.json', bench), bench);

  // 2. The player on the manifest's sample, paused at two frames: a screenshot of each.
  const sample = results.checks.manifest.player;
  if (sample) {
    results.player = [];
    await page.setViewport({ width: 480, height: 360 });
    for (const frame of sample.frames) {
      await page.goto(`${origin}/examples/player.html?src=/data/${sample.file}&frame=${frame}&paused=1&fps=${sample.fps || 30}`, { waitUntil: 'load' });
      const state = await page.evaluate(async () => {
        await window.sacPlayer.ready;
        await window.sacPlayer.rendered();
        return window.sacPlayer.state();
      });
      const shot = path.join(outDir, `player_${frame}.png`);
      await page.screenshot({ path: shot });
      results.player.push({ frame, shot, state });
    }
    if (sample.play) {  // playing: frames decoded ahead in the worker reach the geometry
      await page.goto(`${origin}/examples/player.html?src=/data/${sample.file}&fps=${sample.fps || 30}`, { waitUntil: 'load' });
      await page.evaluate(async () => window.sacPlayer.ready);
      await page.waitForFunction((n) => window.sacPlayer.state().fromWorker >= n, { timeout: 60000 }, sample.play);
      results.playing = await page.evaluate(async () => {
        window.sacPlayer.setPlaying(false);
        return { state: window.sacPlayer.state(), hash: await window.sacPlayer.positionsHash() };
      });
    }
    if (sample.bad) {  // a damaged stream: the player says why and keeps running
      await page.goto(`${origin}/examples/player.html?src=/data/${sample.bad}`, { waitUntil: 'load' });
      results.playerBad = await page.evaluate(async () => {
        const failed = await window.sacPlayer.ready.then(() => 'opened', (e) => e.errorName || String(e));
        await window.sacPlayer.rendered().catch(() => {});
        return { failed, state: window.sacPlayer.state(), message: document.getElementById('msg').textContent };
      });
    }
  }
  results.alive = await page.evaluate(() => 1 + 1) === 2;
} catch (e) {
  results.error = String(e && e.stack || e);
  status = 1;
}
fs.writeFileSync(path.join(outDir, 'results.json'), JSON.stringify(results, null, 1));
if (browser) await browser.close().catch(() => {});
server.close();
clearTimeout(watchdog);
console.log(`run_browser: ${status === 0 ? 'done' : 'failed'}; ${path.join(outDir, 'results.json')}`);
process.exit(status);
