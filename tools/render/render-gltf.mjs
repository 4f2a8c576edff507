#!/usr/bin/env node
// Renders frames of a glTF animation (a facegen export) with three.js's own GLTFLoader and
// AnimationMixer in headless Chromium, side by side in one PNG: what a web viewer plays.
//
// Usage: node tools/render/render-gltf.mjs FILE.glb OUT.png [--frames N] [--size WxH] [--yaw DEG]
//                                          [--zoom Z] [--aim F] [--compare FRAMES.npy] [--chromium PATH]
//   --frames N   frames spread evenly over the animation, first and last included (default 5)
//   --size WxH   size of each frame (default 320x400)
//   --yaw DEG    camera turned about the vertical axis from straight ahead (+z) (default 20)
//   --zoom Z     closer than the framing of the whole first frame by this factor (default 1)
//   --aim F      aim at this fraction of the first frame's height, 0 bottom, 1 top (default 0.5)
//   --compare    also play every keyframe in three.js (Mesh.getVertexPosition: morph targets on the
//                CPU, then the node transforms) and print the largest distance to these frames
//                (float32 npy, frames x vertices x 3, e.g. `facegen export --format npy`, same
//                options); exits non-zero above 1e-4
//   --chromium   the browser (default /usr/bin/chromium; Debian: apt-get install chromium)
//
// Needs `npm ci` in tools/render (three, playwright-core; tools/render-screenshots.sh does it).
// For documentation pictures only: the tests do not use it.

import { readFile, writeFile } from "node:fs/promises";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";

const here = path.dirname(fileURLToPath(import.meta.url));
const args = process.argv.slice(2);
const option = (name, fallback) => {
  const i = args.indexOf(name);
  if (i < 0) return fallback;
  const value = args[i + 1];
  args.splice(i, 2);
  return value;
};
const frames = Number(option("--frames", "5"));
const [width, height] = option("--size", "320x400").split("x").map(Number);
const yaw = Number(option("--yaw", "20"));
const zoom = Number(option("--zoom", "1"));
const aim = Number(option("--aim", "0.5"));
const executablePath = option("--chromium", "/usr/bin/chromium");
const compare = option("--compare", null);
if (args.length !== 2 || !(frames >= 1) || !(width > 0) || !(height > 0) || !(zoom > 0) || !(aim >= 0 && aim <= 1)) {
  console.error("usage: node tools/render/render-gltf.mjs FILE.glb OUT.png [--frames N] [--size WxH] [--yaw DEG] [--zoom Z] [--aim F] [--compare FRAMES.npy] [--chromium PATH]");
  process.exit(2);
}
const [input, output] = args;
const model = await readFile(input);
const reference = compare ? await readFile(compare) : null;

// The page: one canvas, `frames` viewports, a caption under each.
const page_html = `<!doctype html>
<html><head><meta charset="utf-8">
<style>
  body { margin: 0; background: #f4f4f2; font: 14px/1.3 sans-serif; color: #333; }
  #stage { display: inline-block; padding: 8px; background: #f4f4f2; }
  #title { padding: 2px 4px 6px; font-weight: bold; }
  #captions { display: flex; }
  #captions div { width: ${width}px; text-align: center; }
</style>
<script type="importmap">{ "imports": { "three": "/three/build/three.module.js", "three/addons/": "/three/examples/jsm/" } }</script>
</head><body><div id="stage"><div id="title"></div><canvas id="c"></canvas><div id="captions"></div></div>
<script type="module">
import * as THREE from "three";
import { GLTFLoader } from "three/addons/loaders/GLTFLoader.js";

// Largest distance between three.js's playback at each keyframe and the reference npy frames.
async function compareFrames(gltf, clip, show) {
  const bytes = await (await fetch("/reference.npy")).arrayBuffer();
  const view = new DataView(bytes);
  const major = view.getUint8(6);
  const headerLength = major === 1 ? view.getUint16(8, true) : view.getUint32(8, true);
  const start = (major === 1 ? 10 : 12) + headerLength;
  const header = new TextDecoder().decode(new Uint8Array(bytes, 0, start));
  if (!header.includes("'<f4'") || header.includes("'fortran_order': True")) throw new Error("the reference must be C-order float32 npy");
  const [frames, vertices] = header.match(/'shape': \\((\\d+), (\\d+), 3\\)/).slice(1).map(Number);
  const want = new Float32Array(bytes, start, frames * vertices * 3);
  let mesh = null;
  gltf.scene.traverse((o) => { if (o.isMesh) mesh = o; });
  if (mesh.geometry.attributes.position.count !== vertices) throw new Error("vertex counts differ: " + mesh.geometry.attributes.position.count + " vs " + vertices);
  const times = clip.tracks[0].times;
  if (times.length !== frames) throw new Error(times.length + " keyframes vs " + frames + " reference frames");
  const p = new THREE.Vector3();
  let worst = 0;
  for (let t = 0; t < frames; t++) {
    show(times[t]);
    for (let v = 0; v < vertices; v++) {
      mesh.getVertexPosition(v, p).applyMatrix4(mesh.matrixWorld);
      const i = 3 * (t * vertices + v);
      worst = Math.max(worst, Math.hypot(p.x - want[i], p.y - want[i + 1], p.z - want[i + 2]));
    }
  }
  return { frames, vertices, worst };
}

try {
  const frames = ${frames}, width = ${width}, height = ${height}, yaw = ${yaw} * Math.PI / 180;
  const canvas = document.getElementById("c");
  const renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  renderer.setSize(width * frames, height);
  renderer.setClearColor(0xf4f4f2);
  const gltf = await new GLTFLoader().loadAsync("/model.glb");
  const scene = new THREE.Scene();
  scene.add(gltf.scene);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x505050, 1.6));
  const key = new THREE.DirectionalLight(0xffffff, 2.2);
  key.position.set(0.6, 0.8, 1.0);
  scene.add(key);
  const clip = gltf.animations[0];
  if (!clip) throw new Error("the file has no animation");
  const mixer = new THREE.AnimationMixer(gltf.scene);
  // Played once and held: with the default loop, t = duration would wrap to the first frame.
  const action = mixer.clipAction(clip);
  action.setLoop(THREE.LoopOnce, 1);
  action.clampWhenFinished = true;
  action.play();
  // Shows time t: restarts the action (a finished LoopOnce action no longer advances).
  const show = (t) => { action.reset().play(); mixer.setTime(t); gltf.scene.updateMatrixWorld(true); };

  // Frame the first keyframe's bounds, seen from the front (+z), turned by yaw.
  show(0);
  const box = new THREE.Box3();
  gltf.scene.traverse((o) => { if (o.isMesh) { o.geometry.computeBoundingBox(); box.union(o.geometry.boundingBox.clone().applyMatrix4(o.matrixWorld)); } });
  const centre = box.getCenter(new THREE.Vector3());
  centre.y = box.min.y + ${aim} * (box.max.y - box.min.y);
  const size = box.getSize(new THREE.Vector3());
  const camera = new THREE.PerspectiveCamera(22, width / height, 0.01 * size.length(), 100 * size.length());
  const distance = 1.1 / ${zoom} * Math.max(size.y, size.x * height / width) / (2 * Math.tan(THREE.MathUtils.degToRad(11)));
  camera.position.set(centre.x + distance * Math.sin(yaw), centre.y, centre.z + distance * Math.cos(yaw));
  camera.lookAt(centre);

  const extras = gltf.parser.json.asset.extras?.facegen;
  const weights = (named) => Object.entries(named).filter(([, w]) => w > 0).map(([n, w]) => w === 1 ? n : n + " " + w.toFixed(2)).join(" + ");
  const describe = (mix) => "style " + weights(mix.style) + ", geometry " + weights(mix.geometry) + ", " + weights(mix.expression);
  const rigged = () => {
    let mesh = null;
    gltf.scene.traverse((o) => { if (o.isMesh) mesh = o; });
    return "rig " + extras.rig.split("/").pop() + ", " + Object.keys(mesh.morphTargetDictionary ?? {}).length + " named shapes";
  };
  document.getElementById("title").textContent = (extras?.from
    ? describe(extras.from) + (extras.to ? "  \\u2192  " + describe(extras.to) : "")
    : extras?.rig ? rigged() : "") + "   (" + clip.duration.toFixed(2) + " s, played by three.js r" + THREE.REVISION + ")";
  renderer.setScissorTest(true);
  const captions = document.getElementById("captions");
  for (let i = 0; i < frames; i++) {
    const t = frames === 1 ? 0 : clip.duration * i / (frames - 1);
    show(t);
    renderer.setViewport(i * width, 0, width, height);
    renderer.setScissor(i * width, 0, width, height);
    renderer.render(scene, camera);
    const label = document.createElement("div");
    label.textContent = "t = " + t.toFixed(2) + " s";
    captions.appendChild(label);
  }
  if (${reference !== null}) window.compareResult = await compareFrames(gltf, clip, show);
  window.renderDone = "ok";
} catch (err) {
  window.renderDone = "error: " + (err && err.stack || err);
}
</script></body></html>`;

const browser = await chromium.launch({
  executablePath,
  args: ["--use-angle=swiftshader", "--enable-unsafe-swiftshader", "--no-sandbox"],
});
try {
  const page = await browser.newPage({ viewport: { width: width * frames + 16, height: height + 80 } });
  // Serve the page, three.js and the model from a made-up origin (modules do not load from file://).
  await page.route("http://facegen.local/**", async (route) => {
    const url = new URL(route.request().url());
    if (url.pathname === "/index.html") return route.fulfill({ body: page_html, contentType: "text/html" });
    if (url.pathname === "/model.glb") return route.fulfill({ body: model, contentType: "model/gltf-binary" });
    if (url.pathname === "/reference.npy" && reference) return route.fulfill({ body: reference, contentType: "application/octet-stream" });
    if (url.pathname.startsWith("/three/")) {
      const file = path.join(here, "node_modules", url.pathname);
      try {
        return route.fulfill({ body: await readFile(file), contentType: "text/javascript" });
      } catch {
        return route.fulfill({ status: 404, body: "not found" });
      }
    }
    return route.fulfill({ status: 404, body: "not found" });
  });
  page.on("console", (m) => { if (m.type() === "error") console.error("page:", m.text()); });
  await page.goto("http://facegen.local/index.html");
  await page.waitForFunction(() => window.renderDone !== undefined, null, { timeout: 120000 });
  const done = await page.evaluate(() => window.renderDone);
  if (done !== "ok") throw new Error(done);
  await writeFile(output, await page.locator("#stage").screenshot());
  console.log(`render-gltf: ${input} -> ${output} (${frames} frames of ${width}x${height})`);
  if (reference) {
    const r = await page.evaluate(() => window.compareResult);
    console.log(`render-gltf: three.js playback vs ${compare}: largest vertex distance ${r.worst.toExponential(3)} over ${r.frames} keyframes of ${r.vertices} vertices`);
    if (!(r.worst < 1e-4)) process.exitCode = 1;
  }
} finally {
  await browser.close();
}
