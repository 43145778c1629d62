// three.js's GLTFLoader in a real headless Chromium (Debian's /usr/bin/chromium, driven by playwright-core) over a
// glTF file that `imucap export --gltf` wrote: the page loads three and the loader from node_modules, loads the
// file, plays the take to a few times and draws one frame.
//
//   node test/gltf_three.mjs --file FILE.glb [--screenshot OUT.png] [--chromium /usr/bin/chromium]
//
// Prints one JSON object on stdout: the bones (names, parents), skinned meshes, the animation's name, duration,
// track count and the keyframe count of every track, the Hips' world quaternion at t = 0 and at the end, and the
// page's console errors. Exit codes: 0 loaded (the caller judges the report), 1 failed, 77 skipped (no Chromium).
import { existsSync, readFileSync } from 'node:fs';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const args = Object.fromEntries(
  process.argv.slice(2).reduce((pairs, arg, i, all) => {
    if (arg.startsWith('--')) pairs.push([arg.slice(2), all[i + 1]]);
    return pairs;
  }, []),
);
const chromiumPath = args.chromium ?? '/usr/bin/chromium';
if (!existsSync(chromiumPath)) {
  console.log(`SKIP: no Chromium at ${chromiumPath}; install Debian's 'chromium' (scripts/bootstrap does)`);
  process.exit(77);
}
if (!args.file || !existsSync(args.file)) {
  console.error(`gltf_three: the file '${args.file}' does not exist (--file PATH)`);
  process.exit(1);
}
const { chromium } = await import('playwright-core');
const webDir = resolve(dirname(fileURLToPath(import.meta.url)), '..');
const threeDir = join(webDir, 'node_modules', 'three');
const origin = 'http://imucap.invalid';

const page = `<!doctype html><html><body style="margin:0">
<script type="importmap">{"imports": {"three": "/three/build/three.module.js", "three/addons/": "/three/examples/jsm/"}}</script>
<script type="module">
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
window.runCheck = async () => {
  const gltf = await new GLTFLoader().loadAsync('/take');
  const scene = gltf.scene;
  const bones = [];
  const meshes = [];
  scene.traverse((o) => {
    if (o.isBone) bones.push({ name: o.name, parent: o.parent?.isBone ? o.parent.name : null, driven: o.userData.imucap_driven ?? null });
    if (o.isSkinnedMesh) meshes.push({ name: o.name, bones: o.skeleton.bones.length, vertices: o.geometry.attributes.position.count });
  });
  const clip = gltf.animations[0];
  const mixer = new THREE.AnimationMixer(scene);
  mixer.clipAction(clip).play();
  const hips = scene.getObjectByName('Hips');
  const at = (t) => {
    mixer.setTime(t);
    scene.updateMatrixWorld(true);
    const q = new THREE.Quaternion();
    hips.getWorldQuaternion(q);
    return [q.x, q.y, q.z, q.w];
  };
  const report = {
    bones,
    skinnedMeshes: meshes,
    animations: gltf.animations.length,
    clip: clip ? { name: clip.name, duration: clip.duration, tracks: clip.tracks.length,
                   keyframes: clip.tracks.map((t) => t.times.length) } : null,
    hipsStart: at(0),
    hipsEnd: at(clip.duration),
    sceneExtras: scene.userData,
  };
  const renderer = new THREE.WebGLRenderer({ antialias: true });
  renderer.setSize(640, 480);
  document.body.appendChild(renderer.domElement);
  const camera = new THREE.PerspectiveCamera(40, 640 / 480, 0.05, 50);
  camera.position.set(0, 1.1, 4.0);
  camera.lookAt(0, 0.9, 0);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x444444, 2.5));
  scene.background = new THREE.Color(0x202428);
  at(clip.duration / 2);
  renderer.render(scene, camera);
  report.rendered = true;
  return report;
};
window.ready = true;
</script></body></html>`;

let browser = null;
try {
  browser = await chromium.launch({
    executablePath: chromiumPath,
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run', '--disable-background-networking',
           '--disable-component-update', '--disable-sync', '--enable-unsafe-swiftshader'],
  });
  const tab = await browser.newPage({ viewport: { width: 640, height: 480 } });
  const consoleErrors = [];
  tab.on('console', (m) => { if (m.type() === 'error') consoleErrors.push(m.text()); });
  tab.on('pageerror', (e) => consoleErrors.push(String(e)));
  await tab.route(`${origin}/**`, (route) => {
    const path = new URL(route.request().url()).pathname;
    if (path === '/') return route.fulfill({ contentType: 'text/html', body: page });
    if (path === '/take') return route.fulfill({ contentType: 'model/gltf-binary', body: readFileSync(args.file) });
    if (path.startsWith('/three/')) {
      const file = join(threeDir, path.slice('/three/'.length));
      if (file.startsWith(threeDir) && existsSync(file)) {
        return route.fulfill({ contentType: 'text/javascript', body: readFileSync(file) });
      }
    }
    return route.fulfill({ status: 404, body: 'not found' });
  });
  await tab.goto(`${origin}/`);
  await tab.waitForFunction(() => window.ready === true, null, { timeout: 60_000 });
  const report = await tab.evaluate(() => window.runCheck());
  if (args.screenshot) await tab.screenshot({ path: args.screenshot });
  report.consoleErrors = consoleErrors;
  console.log(JSON.stringify(report));
} catch (e) {
  console.error(`gltf_three: ${e?.message ?? e}`);
  process.exitCode = 1;
} finally {
  if (browser) await browser.close().catch(() => {});
}
