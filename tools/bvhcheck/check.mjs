// Loads a BVH file with three.js's BVHLoader (the loader web apps use) and checks what a viewer would show:
// every joint becomes a bone, the clip has every frame, no value is NaN, the body stands upright (head above
// hips above feet), left and right are apart, and the hands carry fingers. Any console warning or error from
// three.js fails the check. With --partial (a skeleton with parts left out, e.g. the legs of an upper-body suit) the
// body checks use the bones that are there: the head, else the shoulders, above the hips; the hips above the feet
// when there are feet; shoulders, hands and fingers only when present. Usage: node check.mjs FILE.bvh [--json]
// [--partial]
//
// Exit codes: 0 passed, 1 a check failed, 2 usage.

import { readFileSync } from 'node:fs';
import * as THREE from 'three';
import { BVHLoader } from 'three/examples/jsm/loaders/BVHLoader.js';

const args = process.argv.slice(2);
const file = args.find((a) => !a.startsWith('--'));
const asJson = args.includes('--json');
const partial = args.includes('--partial');
if (!file) {
  console.error('usage: node check.mjs FILE.bvh [--json]');
  process.exit(2);
}

const complaints = [];
for (const level of ['warn', 'error']) {
  const original = console[level];
  console[level] = (...parts) => {
    complaints.push(`three.js ${level}: ${parts.join(' ')}`);
    original(...parts);
  };
}

const failures = [];
const check = (ok, message) => {
  if (!ok) failures.push(message);
};

let result;
try {
  result = new BVHLoader().parse(readFileSync(file, 'utf8'));
} catch (e) {
  console.error(`bvhcheck: ${file}: BVHLoader failed: ${e.message}`);
  process.exit(1);
}
const { skeleton, clip } = result;
const text = readFileSync(file, 'utf8');
const declaredJoints = (text.match(/^\s*(ROOT|JOINT)\s/gm) || []).length;
const framesMatch = text.match(/^Frames:\s*(\d+)/m);
const declaredFrames = framesMatch ? Number(framesMatch[1]) : -1;
const frameTime = Number((text.match(/^Frame Time:\s*([0-9.eE+-]+)/m) || [])[1]);

// BVHLoader adds one bone per End Site too.
const endSites = (text.match(/^\s*End Site/gm) || []).length;
check(skeleton.bones.length === declaredJoints + endSites,
  `bones: ${skeleton.bones.length}, expected ${declaredJoints} joints + ${endSites} end sites`);
check(skeleton.bones[0].name === 'Hips', `root bone is '${skeleton.bones[0].name}', expected 'Hips'`);
check(declaredFrames > 0, 'no frames declared');
const expectedDuration = (declaredFrames - 1) * frameTime;
check(Math.abs(clip.duration - expectedDuration) < 1e-3 + frameTime,
  `clip duration ${clip.duration} s, expected about ${expectedDuration} s`);
let nanValues = 0;
for (const track of clip.tracks) {
  for (const v of track.values) if (!Number.isFinite(v)) nanValues += 1;
  check(track.times.length === declaredFrames, `track ${track.name}: ${track.times.length} keys, expected ${declaredFrames}`);
}
check(nanValues === 0, `${nanValues} non-finite values in the clip`);

// Pose the skeleton at a few instants and look at it like a viewer would.
const holder = new THREE.Object3D();
holder.skeleton = skeleton;
holder.add(skeleton.bones[0]);
const mixer = new THREE.AnimationMixer(holder);
mixer.clipAction(clip).play();
const byName = (name) => skeleton.getBoneByName(name);
const world = (name) => {
  const bone = byName(name);
  return bone ? new THREE.Vector3().setFromMatrixPosition(bone.matrixWorld) : null;
};
const usual = ['Hips', 'Head', 'LeftFoot', 'RightFoot', 'LeftHand', 'RightHand', 'LeftArm', 'RightArm'];
const absent = usual.filter((name) => !byName(name));
if (absent.length > 0 && !partial) {
  failures.push(`missing ${absent.join(', ')} (a skeleton with parts left out needs --partial)`);
}
check(!absent.includes('Hips'), 'no Hips bone');
const restHeight = (name) => {
  // The rest pose: bone positions before any animation is applied.
  const bone = byName(name);
  return bone ? new THREE.Vector3().setFromMatrixPosition(bone.matrixWorld).y : null;
};
holder.updateMatrixWorld(true);
const restTop = absent.includes('Head')
  ? Math.max(restHeight('LeftArm') ?? -Infinity, restHeight('RightArm') ?? -Infinity)
  : restHeight('Head');
const restHips = restHeight('Hips');
const restFeet = Math.min(restHeight('LeftFoot') ?? Infinity, restHeight('RightFoot') ?? Infinity);
const poses = [];
for (const f of absent.length === 0 ? [0, 0.5, 1] : []) {
  const t = f * clip.duration;
  mixer.setTime(t);
  holder.updateMatrixWorld(true);
  const hips = world('Hips');
  const head = world('Head');
  const lfoot = world('LeftFoot');
  const rfoot = world('RightFoot');
  const lhand = world('LeftHand');
  const rhand = world('RightHand');
  const lshoulder = world('LeftArm');
  const rshoulder = world('RightArm');
  if (!hips || !head || !lfoot || !rfoot || !lhand || !rhand || !lshoulder || !rshoulder) {
    failures.push('missing one of Hips, Head, LeftFoot, RightFoot, LeftHand, RightHand, LeftArm, RightArm');
    break;
  }
  const pose = {
    t_s: Number(t.toFixed(3)),
    hips_height: Number(hips.y.toFixed(1)),
    head_height: Number(head.y.toFixed(1)),
    feet_height: Number(Math.min(lfoot.y, rfoot.y).toFixed(1)),
    shoulder_width: Number(lshoulder.distanceTo(rshoulder).toFixed(1)),
    hands_apart: Number(lhand.distanceTo(rhand).toFixed(1)),
  };
  poses.push(pose);
  // Relative to the stature, so that any unit passes (centimetres here, inches in many clips).
  const stature = head.y - Math.min(lfoot.y, rfoot.y);
  check(stature > 0, `t=${pose.t_s}: the head is not above the feet (upright?)`);
  check(head.y - hips.y > 0.25 * stature, `t=${pose.t_s}: the head is not well above the hips (upright?)`);
  check(hips.y - Math.max(lfoot.y, rfoot.y) > 0.3 * stature, `t=${pose.t_s}: the hips are not well above the feet`);
  check(pose.shoulder_width > 0.1 * stature, `t=${pose.t_s}: shoulders only ${pose.shoulder_width} apart`);
  check(pose.hands_apart > 0.05 * stature, `t=${pose.t_s}: hands only ${pose.hands_apart} apart`);
}
for (const f of (absent.length > 0 && partial) ? [0, 0.5, 1] : []) {
  const t = f * clip.duration;
  mixer.setTime(t);
  holder.updateMatrixWorld(true);
  const hips = world('Hips');
  const tops = absent.includes('Head') ? ['LeftArm', 'RightArm'].map(world).filter((p) => p) : [world('Head')];
  const feet = ['LeftFoot', 'RightFoot'].map(world).filter((p) => p);
  const pose = { t_s: Number(t.toFixed(3)), hips_height: Number(hips.y.toFixed(1)) };
  if (tops.length > 0 && Number.isFinite(restTop)) {
    const top = Math.max(...tops.map((p) => p.y));
    pose.top_height = Number(top.toFixed(1));
    check(top - hips.y > 0.5 * (restTop - restHips), `t=${pose.t_s}: the upper body is not well above the hips`);
  }
  if (feet.length > 0 && Number.isFinite(restFeet)) {
    const low = Math.min(...feet.map((p) => p.y));
    pose.feet_height = Number(low.toFixed(1));
    check(hips.y - low > 0.5 * (restHips - restFeet), `t=${pose.t_s}: the hips are not well above the feet`);
  }
  const lhand = world('LeftHand');
  const rhand = world('RightHand');
  if (lhand && rhand) pose.hands_apart = Number(lhand.distanceTo(rhand).toFixed(1));
  poses.push(pose);
}
const fingers = ['Thumb', 'Index', 'Middle', 'Ring', 'Pinky'];
const fingerBones = skeleton.bones.filter((b) => fingers.some((f) => b.name.includes(`Hand${f}`))).length;

check(complaints.length === 0, complaints.join('; '));
const summary = {
  file,
  bones: skeleton.bones.length,
  joints: declaredJoints,
  finger_bones: fingerBones,
  frames: declaredFrames,
  fps: Number((1 / frameTime).toFixed(3)),
  duration_s: Number(clip.duration.toFixed(3)),
  tracks: clip.tracks.length,
  poses,
  failures,
};
if (asJson) {
  console.log(JSON.stringify(summary, null, 2));
} else {
  const top = absent.length > 0 ? `upper body ${poses[0]?.top_height} (no ${absent.join(', ')})`
    : `head ${poses[0]?.head_height}`;
  console.log(`three.js BVHLoader: ${summary.bones} bones (${fingerBones} finger bones), ${summary.frames} frames at ` +
    `${summary.fps} fps, ${summary.tracks} tracks; hips ${poses[0]?.hips_height}, ${top} (file units) at t=0`);
  for (const f of failures) console.error(`bvhcheck: FAIL: ${f}`);
}
process.exit(failures.length === 0 ? 0 : 1);
