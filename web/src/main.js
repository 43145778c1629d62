// The imucap viewer: a three.js view of the live avatar and scene, the panels, and the session's controls.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import './style.css';
import { Avatar } from './avatar.js';
import { Connection } from './connection.js';
import { positionFromEnu } from './frames.js';
import { SceneObjects } from './objects.js';
import { Panels, toast } from './panels.js';
import { chooseQuality } from './quality.js';

// ---- the 3D view ----------------------------------------------------------------------------------------------
const container = document.getElementById('viewport');
const quality = chooseQuality();
const renderer = new THREE.WebGLRenderer({ antialias: !quality.low, preserveDrawingBuffer: true });
renderer.setPixelRatio(quality.low ? 1 : Math.min(window.devicePixelRatio, 2));
renderer.setSize(window.innerWidth, window.innerHeight);
renderer.outputColorSpace = THREE.SRGBColorSpace;
renderer.toneMapping = THREE.ACESFilmicToneMapping;
renderer.shadowMap.enabled = !quality.low;
renderer.shadowMap.type = THREE.PCFShadowMap;
container.appendChild(renderer.domElement);

const scene = new THREE.Scene();
scene.background = new THREE.Color('#151b23');
scene.fog = new THREE.Fog('#151b23', 9, 22);

const camera = new THREE.PerspectiveCamera(38, window.innerWidth / window.innerHeight, 0.05, 100);
camera.position.set(2.6, 1.7, 3.2);
const controls = new OrbitControls(camera, renderer.domElement);
controls.target.set(0, 0.95, 0);
controls.enableDamping = true;
controls.dampingFactor = 0.1;
controls.minDistance = 0.4;
controls.maxDistance = 14;
controls.maxPolarAngle = Math.PI * 0.495;
controls.update();

scene.add(new THREE.HemisphereLight('#dfe9f5', '#2a2f38', 1.35));
const sun = new THREE.DirectionalLight('#ffffff', 2.1);
sun.position.set(3, 6, 4);
sun.castShadow = true;
sun.shadow.mapSize.set(1024, 1024);
sun.shadow.camera.left = -3;
sun.shadow.camera.right = 3;
sun.shadow.camera.top = 3;
sun.shadow.camera.bottom = -3;
sun.shadow.camera.near = 1;
sun.shadow.camera.far = 15;
sun.shadow.bias = -0.0005;
scene.add(sun);
scene.add(sun.target);
const rim = new THREE.DirectionalLight('#8fb4ff', 0.7);
rim.position.set(-4, 3, -5);
scene.add(rim);

const floor = new THREE.Mesh(
  new THREE.CircleGeometry(12, 64),
  new THREE.MeshStandardMaterial({ color: '#1b222c', roughness: 0.95, metalness: 0 }),
);
floor.rotation.x = -Math.PI / 2;
floor.receiveShadow = true;
scene.add(floor);
const grid = new THREE.GridHelper(20, 40, '#3a4656', '#26303c');
grid.position.y = 0.001;
scene.add(grid);
// ENU axes at the origin: east (red) is three.js +x, north (green) is three.js -z.
const axes = new THREE.Group();
const axis = (dir, colour) => axes.add(new THREE.ArrowHelper(dir, new THREE.Vector3(0, 0.002, 0), 0.45, colour, 0.07, 0.04));
axis(new THREE.Vector3(1, 0, 0), '#d9534f');
axis(new THREE.Vector3(0, 0, -1), '#4caf50');
scene.add(axes);

let avatar = null;
let avatarKey = '';
let objects = null;

// The side panel covers the right of the window: centre the view on what is left of it.
function resize() {
  const w = window.innerWidth;
  const h = window.innerHeight;
  const side = document.querySelector('.side');
  const covered = side && w > 900 ? side.getBoundingClientRect().width + 14 : 0;
  camera.aspect = (w + covered) / h;
  camera.setViewOffset(w + covered, h, covered, 0, w, h);
  renderer.setSize(w, h);
}
window.addEventListener('resize', resize);
resize();

// ---- state shared with the browser test -------------------------------------------------------------------------
// `segments` is the newest snapshot's per-node state (flags, health, channel), `drawn` what each segment is drawn as
// (avatar.js, segmentStatus), `nodes` the node names in the same order.
const stats = {
  snapshots: 0, posesRendered: 0, frames: 0, descriptions: 0, errors: [], lastFrameIndex: 0, calibration: null,
  recording: null, nodes: [], segments: [], drawn: [], quality,
};
window.imucapViewer = { stats, command: (name, args) => connection.command(name, args) };

// ---- the connection ---------------------------------------------------------------------------------------------
const panels = new Panels();
let latest = null;
let latestApplied = null;
let follow = true;
const followTarget = new THREE.Vector3(0, 0.95, 0);

const connection = new Connection({
  onDescription(description) {
    stats.descriptions++;
    stats.nodes = description.nodes.map((n) => n.name);
    // A scene load sends the description again: the skeleton usually stays, only the objects change.
    const nodesKey = JSON.stringify(description.nodes) + JSON.stringify(description.profile);
    if (avatar && nodesKey !== avatarKey) {
      scene.remove(avatar.group);
      avatar.dispose();
      avatar = null;
    }
    if (!avatar) {
      avatar = new Avatar(description);
      avatar.setStatusColours(document.getElementById('status-colours').checked);
      scene.add(avatar.group);
      avatarKey = nodesKey;
    }
    if (objects) {
      scene.remove(objects.group);
      objects.dispose();
    }
    objects = new SceneObjects(description.scene);
    scene.add(objects.group);
    latestApplied = null;
    panels.setDescription(description);
  },
  onSnapshot(snapshot) {
    stats.snapshots++;
    stats.lastFrameIndex = snapshot.frameIndex;
    stats.calibration = snapshot.calibration;
    stats.recording = snapshot.recording;
    stats.segments = snapshot.segments.map(({ flags, health, channel }) => ({ flags, health, channel }));
    latest = snapshot;
  },
  onState(connected) {
    panels.setConnected(connected);
  },
  onError(message) {
    stats.errors.push(message);
    console.warn(`imucap viewer: ${message}`);
  },
});

// ---- controls -----------------------------------------------------------------------------------------------------
async function run(name, args, done) {
  try {
    const result = await connection.command(name, args);
    toast(done(result));
  } catch (e) {
    toast(e.message, true);
  }
}

const STEP_NAMES = { gyro: 'Gyro', mag: 'Magnetometer', tpose: 'T-pose', npose: 'N-pose' };
for (const button of document.querySelectorAll('[data-calibrate]')) {
  button.addEventListener('click', () => {
    const step = button.dataset.calibrate;
    run('calibrate', { step }, (r) => r.message ?? `${STEP_NAMES[step]} calibration started`);
  });
}
document.getElementById('cal-cancel').addEventListener('click', () => run('cancel_calibration', {}, () => 'calibration cancelled'));
document.getElementById('rec-start').addEventListener('click', () => {
  const path = document.getElementById('rec-path').value.trim();
  run('start_recording', path ? { path } : {}, (r) => `recording to ${r.path}`);
});
document.getElementById('rec-stop').addEventListener('click', () => run('stop_recording', {}, (r) => `recording saved: ${r.path ?? ''}`));
document.getElementById('rec-export').addEventListener('click', () => run('export_bvh', {}, (r) => `exported ${r.path}`));
document.getElementById('status-colours').addEventListener('change', (e) => avatar?.setStatusColours(e.target.checked));
document.getElementById('follow').addEventListener('change', (e) => {
  follow = e.target.checked;
});

// ---- the render loop ------------------------------------------------------------------------------------------------
const perf = document.getElementById('perf');
let windowStart = performance.now();
let windowFrames = 0;
let windowPoses = 0;
let lastPanelUpdate = 0;
let shownAge = 0;
const rootThree = new THREE.Vector3();

function frame(now) {
  requestAnimationFrame(frame);
  stats.frames++;
  windowFrames++;
  if (latest && latest !== latestApplied && avatar) {
    latestApplied = latest;
    avatar.update(latest);
    objects.update(latest);
    stats.posesRendered++;
    stats.drawn = avatar.drawnStatus();
    windowPoses++;
    shownAge = latest.ageMs;
    if (follow && latest.frameIndex > 0) {
      positionFromEnu(latest.root, rootThree);
      followTarget.set(rootThree.x, Math.max(0.6, rootThree.y), rootThree.z);
    }
    if (now - lastPanelUpdate > 100) {
      lastPanelUpdate = now;
      panels.update(latest);
    }
  }
  if (follow) {
    const delta = followTarget.clone().sub(controls.target).multiplyScalar(0.08);
    controls.target.add(delta);
    camera.position.add(delta);
  }
  controls.update();
  renderer.render(scene, camera);
  const elapsed = now - windowStart;
  if (elapsed >= 1000) {
    const fps = (windowFrames * 1000) / elapsed;
    const poses = (windowPoses * 1000) / elapsed;
    perf.textContent = `render ${fps.toFixed(0)} fps · poses ${poses.toFixed(0)}/s · age ${shownAge.toFixed(1)} ms${quality.low ? ` · ${quality.reason}: no shadows` : ''}`;
    stats.fps = fps;
    stats.posesPerSecond = poses;
    windowStart = now;
    windowFrames = 0;
    windowPoses = 0;
  }
}
requestAnimationFrame(frame);
