// Checks a glTF written by `ddc export --format gltf`:
//   node check.mjs FILE.glb EXPECTED.f32 FRAMES VERTICES
// EXPECTED.f32: little-endian f32 positions [FRAMES][VERTICES][3] in the file's vertex order.
// Prints one JSON line: {"errors", "warnings", "max_diff", "frames"}: the Khronos glTF
// Validator's issue counts, and the largest coordinate difference between the positions
// three.js's GLTFLoader + AnimationMixer give at each keyframe (headless Chromium) and the
// expected ones. Exit status 0 when the checks ran (the caller judges the numbers).
import fs from 'node:fs';
import http from 'node:http';
import path from 'node:path';
import { fileURLToPath } from 'node:url';
import validator from 'gltf-validator';
import { chromium } from 'playwright-core';

const here = path.dirname(fileURLToPath(import.meta.url));
const [glbPath, expectedPath, framesArg, vertsArg] = process.argv.slice(2);
const frames = Number(framesArg), verts = Number(vertsArg);
const glb = fs.readFileSync(glbPath);

const report = await validator.validateBytes(new Uint8Array(glb));
const issues = report.issues;
const firstErrors = issues.messages.filter((m) => m.severity === 0).slice(0, 5);

const chromiumPath = process.env.DDC_CHROMIUM || '/usr/bin/chromium';
const server = http.createServer((req, res) => {
  const url = decodeURIComponent(req.url.split('?')[0]);
  if (url === '/model.glb') { res.writeHead(200, { 'content-type': 'model/gltf-binary' }); res.end(glb); return; }
  if (url === '/' ) {
    res.writeHead(200, { 'content-type': 'text/html' });
    res.end(`<!doctype html><script type="importmap">{"imports":{"three":"/three/build/three.module.js","three/addons/":"/three/examples/jsm/"}}</script>
<script type="module">
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
window.run = async () => {
  const gltf = await new GLTFLoader().loadAsync('/model.glb');
  let mesh = null;
  gltf.scene.traverse((o) => { if (o.isMesh && !mesh) mesh = o; });
  const clip = gltf.animations[0];
  const mixer = new THREE.AnimationMixer(gltf.scene);
  // Played once and held at the end: a looping action wraps the last key's time to frame 0.
  const action = mixer.clipAction(clip);
  action.setLoop(THREE.LoopOnce);
  action.clampWhenFinished = true;
  action.play();
  const times = clip.tracks[0].times;
  const g = mesh.geometry, base = g.attributes.position, targets = g.morphAttributes.position;
  const out = [];
  for (let k = 0; k < times.length; k++) {
    mixer.setTime(times[k]);
    const w = mesh.morphTargetInfluences;
    const p = new Float32Array(base.count * 3);
    for (let i = 0; i < base.count; i++) {
      let x = base.getX(i), y = base.getY(i), z = base.getZ(i);
      for (let j = 0; j < targets.length; j++) {
        if (w[j] !== 0) { x += w[j] * targets[j].getX(i); y += w[j] * targets[j].getY(i); z += w[j] * targets[j].getZ(i); }
      }
      p[3 * i] = x; p[3 * i + 1] = y; p[3 * i + 2] = z;
    }
    out.push(Array.from(p));
  }
  return { frames: out, relative: g.morphTargetsRelative };
};
window.ready = true;
</script>`);
    return;
  }
  const file = path.join(here, 'node_modules', path.normalize(url).replace(/^([/\\])+/, ''));
  if (!file.startsWith(path.join(here, 'node_modules')) || !fs.existsSync(file)) { res.writeHead(404); res.end(); return; }
  res.writeHead(200, { 'content-type': file.endsWith('.js') ? 'text/javascript' : 'application/octet-stream' });
  res.end(fs.readFileSync(file));
});
await new Promise((r) => server.listen(0, '127.0.0.1', r));
const port = server.address().port;
const browser = await chromium.launch({ executablePath: chromiumPath, args: ['--no-sandbox', '--headless=new'] });
let maxDiff = Infinity, got = 0, relative = null;
try {
  const page = await browser.newPage();
  await page.goto(`http://127.0.0.1:${port}/`);
  await page.waitForFunction(() => window.ready === true);
  const result = await page.evaluate(() => window.run());
  relative = result.relative;
  const expected = new Float32Array(fs.readFileSync(expectedPath).buffer.slice(0));
  got = result.frames.length;
  maxDiff = 0;
  if (got !== frames) maxDiff = Infinity;
  for (let k = 0; k < Math.min(got, frames); k++) {
    const f = result.frames[k];
    if (f.length !== verts * 3) { maxDiff = Infinity; break; }
    for (let i = 0; i < f.length; i++) {
      const d = Math.abs(f[i] - expected[k * verts * 3 + i]);
      if (d > maxDiff) maxDiff = d;
    }
  }
} finally {
  await browser.close();
  server.close();
}
console.log(JSON.stringify({
  errors: issues.numErrors, warnings: issues.numWarnings, first_errors: firstErrors,
  max_diff: Number.isFinite(maxDiff) ? maxDiff : null, frames: got, morph_relative: relative,
}));
