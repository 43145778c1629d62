// The avatar: one object per node of the 47-node skeleton, placed at its joint and turned by its segment
// orientation every snapshot. The geometry of each segment is built in imucap's segment frame (x forward, y left,
// z up in the T-pose) from the description's bone vectors, so the fingers, hands and feet follow their own
// sensors. Each segment's colour shows its sensor's state; a hand part touching an object glows. A segment whose
// node has no sensor fitted (a partial suit) follows the undriven rule of libs/body and is drawn grey and
// translucent, so what the sensors measure stands apart from what the skeleton fills in.
import * as THREE from 'three';
import { RoundedBoxGeometry } from 'three/addons/geometries/RoundedBoxGeometry.js';
import { mergeGeometries } from 'three/addons/utils/BufferGeometryUtils.js';
import { positionFromEnu, quaternionFromEnu } from './frames.js';
import { NODE_HEALTH_NOT_FITTED, SegmentFlags } from './protocol.js';

export const STATUS_COLOURS = {
  ok: new THREE.Color('#d5dde7'),
  uncalibrated: new THREE.Color('#8d9db3'),
  disturbed: new THREE.Color('#f2a541'),
  missing: new THREE.Color('#e05260'),
  undriven: new THREE.Color('#6d7683'),
};
/** How opaque an undriven segment is drawn (the others are opaque). */
export const UNDRIVEN_OPACITY = 0.32;
const PLAIN_COLOUR = new THREE.Color('#c9d2dc');
const CONTACT_GLOW = new THREE.Color('#2fd18b');
const UP = new THREE.Vector3(0, 1, 0);

/**
 * The state a segment's colour shows. 'undriven': no sensor of this node is fitted (its health says "not fitted",
 * or the sensor map gives it no channel), so its pose comes from the undriven rule. 'missing': a fitted sensor
 * without data this frame, or a node health other than ok.
 */
export function segmentStatus(flags, health, channel = 0) {
  if (!(flags & SegmentFlags.driven) && (health === NODE_HEALTH_NOT_FITTED || channel < 0)) return 'undriven';
  if (!(flags & SegmentFlags.present) || health !== 0) return 'missing';
  if (flags & SegmentFlags.magDisturbed) return 'disturbed';
  if (!(flags & SegmentFlags.gyroCalibrated) || !(flags & SegmentFlags.aligned)) return 'uncalibrated';
  return 'ok';
}

function vec(a) {
  return new THREE.Vector3(a[0], a[1], a[2]);
}

/** A limb between the joint (origin) and `bone`, tapering from r0 to r1, with round ends. */
function taperedLimb(bone, r0, r1) {
  const length = Math.max(bone.length(), 1e-3);
  const radial = r0 < 0.015 ? 10 : 18;
  const parts = [
    new THREE.CylinderGeometry(r1, r0, length, radial, 1, true).translate(0, length / 2, 0),
    new THREE.SphereGeometry(r0, radial, Math.ceil(radial / 2)),
    new THREE.SphereGeometry(r1, radial, Math.ceil(radial / 2)).translate(0, length, 0),
  ];
  const merged = mergeGeometries(parts.map((g) => g.toNonIndexed()));
  parts.forEach((g) => g.dispose());
  merged.applyQuaternion(new THREE.Quaternion().setFromUnitVectors(UP, bone.clone().normalize()));
  return merged;
}

function roundedBox(sx, sy, sz, radius, centre) {
  const r = Math.min(radius, sx / 2, sy / 2, sz / 2) * 0.999;
  return new RoundedBoxGeometry(sx, sy, sz, 3, r).translate(centre.x, centre.y, centre.z);
}

const LIMB_RADII = {
  shoulder: [0.042, 0.04],
  upper_arm: [0.047, 0.037],
  forearm: [0.036, 0.027],
  thigh: [0.074, 0.052],
  shank: [0.05, 0.034],
};
const FINGER_RADII = {
  thumb: [0.0115, 0.0105, 0.0095],
  index: [0.0095, 0.0087, 0.008],
  middle: [0.0098, 0.009, 0.0082],
  ring: [0.0092, 0.0085, 0.0078],
  little: [0.0082, 0.0075, 0.007],
};

function segmentGeometry(node, nodes, handWidth) {
  const bone = vec(node.bone_m);
  const length = bone.length();
  switch (node.kind) {
    case 'pelvis': {
      const hip = nodes.find((n) => n.kind === 'thigh');
      const width = 2 * Math.abs(hip ? hip.joint_offset_m[1] : 0.09) + 0.11;
      return roundedBox(0.2, width, length + 0.07, 0.05, new THREE.Vector3(0, 0, length / 2 - 0.015));
    }
    case 'chest': {
      const shoulder = nodes.find((n) => n.kind === 'upper_arm');
      const clavicle = nodes.find((n) => n.kind === 'shoulder');
      const span = 2 * (Math.abs(shoulder ? shoulder.joint_offset_m[1] : 0.18) + Math.abs(clavicle ? clavicle.joint_offset_m[1] : 0.02));
      const lower = roundedBox(0.19, span * 0.62, length * 0.55, 0.06, new THREE.Vector3(0, 0, length * 0.3));
      const upper = roundedBox(0.21, span * 0.78, length * 0.55, 0.07, new THREE.Vector3(0, 0, length * 0.68));
      const merged = mergeGeometries([lower.toNonIndexed(), upper.toNonIndexed()]);
      lower.dispose();
      upper.dispose();
      return merged;
    }
    case 'head': {
      const neck = taperedLimb(new THREE.Vector3(0, 0, length * 0.32), 0.047, 0.045);
      const skull = new THREE.SphereGeometry(1, 28, 18).scale(0.1, 0.083, 0.118).translate(0.01, 0, length * 0.62);
      const nose = new THREE.SphereGeometry(0.018, 10, 8).scale(1.2, 0.8, 1.3).translate(0.098, 0, length * 0.58);
      const merged = mergeGeometries([neck, skull.toNonIndexed(), nose.toNonIndexed()]);
      [neck, skull, nose].forEach((g) => g.dispose());
      return merged;
    }
    case 'hand': {
      const geometry = roundedBox(handWidth, length, 0.03, 0.012, new THREE.Vector3(0, length / 2, 0));
      geometry.applyQuaternion(new THREE.Quaternion().setFromUnitVectors(UP, bone.clone().normalize()));
      return geometry;
    }
    case 'foot': {
      const heel = vec(node.heel_m ?? [-0.05, 0, -0.07]);
      const toe = vec(node.toe_m ?? [0.2, 0, -0.07]);
      const height = Math.max(-heel.z, 0.04) + 0.015;
      return roundedBox(toe.x - heel.x, 0.095, height, 0.03, new THREE.Vector3((heel.x + toe.x) / 2, heel.y, heel.z + height / 2));
    }
    case 'phalanx': {
      const radii = FINGER_RADII[node.finger] ?? FINGER_RADII.index;
      const r0 = radii[node.phalanx] ?? 0.009;
      const r1 = node.phalanx === 2 ? r0 * 0.85 : (radii[node.phalanx + 1] ?? r0);
      return taperedLimb(length > 1e-4 ? bone : new THREE.Vector3(0, 0.02, 0), r0, r1);
    }
    default: {
      const [r0, r1] = LIMB_RADII[node.kind] ?? [0.04, 0.035];
      return taperedLimb(length > 1e-4 ? bone : new THREE.Vector3(0, 0, 0.05), r0, r1);
    }
  }
}

export class Avatar {
  constructor(description) {
    this.group = new THREE.Group();
    this.group.name = 'avatar';
    this.group.visible = false;
    this.statusColours = true;
    this.segments = [];
    const nodes = description.nodes;
    const handWidths = description.profile?.hand_width_m ?? [0.085, 0.085];
    for (const node of nodes) {
      const material = new THREE.MeshStandardMaterial({ color: STATUS_COLOURS.uncalibrated, roughness: 0.55, metalness: 0.05 });
      const handWidth = node.side === 'right' ? handWidths[1] : handWidths[0];
      const mesh = new THREE.Mesh(segmentGeometry(node, nodes, handWidth), material);
      mesh.castShadow = true;
      mesh.name = node.name;
      const holder = new THREE.Group();
      holder.add(mesh);
      this.group.add(holder);
      this.segments.push({ node, holder, material, status: 'uncalibrated', drawn: 'uncalibrated' });
    }
    // Which hand (0 left, 1 right) each node belongs to, for contact highlights.
    this.handOf = nodes.map((n) => (n.kind === 'hand' || n.kind === 'phalanx' ? (n.side === 'left' ? 0 : 1) : -1));
  }

  setStatusColours(on) {
    this.statusColours = on;
    for (const s of this.segments) s.status = null; // recolour on the next update
  }

  /** Places every segment from a decoded snapshot. */
  update(snapshot) {
    if (snapshot.frameIndex === 0) return;
    this.group.visible = true;
    const touching = snapshot.hands.map((h) => h.present && (h.contacts.length > 0 || h.holding >= 0));
    const count = Math.min(this.segments.length, snapshot.segments.length);
    for (let i = 0; i < count; i++) {
      const seg = snapshot.segments[i];
      const s = this.segments[i];
      positionFromEnu(seg.joint, s.holder.position);
      quaternionFromEnu(seg.q, s.holder.quaternion);
      const status = segmentStatus(seg.flags, seg.health, seg.channel);
      const glow = this.handOf[i] >= 0 && touching[this.handOf[i]];
      const key = `${status}${glow ? '+' : ''}`;
      if (s.status !== key) {
        s.status = key;
        s.drawn = status;
        s.material.color.copy(this.statusColours ? STATUS_COLOURS[status] : PLAIN_COLOUR);
        s.material.emissive.copy(glow ? CONTACT_GLOW : new THREE.Color(0, 0, 0));
        s.material.emissiveIntensity = glow ? 0.55 : 0;
        // Undriven segments are see-through whatever the colour setting: which parts the sensors drive stays
        // visible with "status colours" off too.
        const undriven = status === 'undriven';
        if (s.material.transparent !== undriven) {
          s.material.transparent = undriven;
          s.material.depthWrite = !undriven;
          s.material.needsUpdate = true;
        }
        s.material.opacity = undriven ? UNDRIVEN_OPACITY : 1;
        s.holder.children[0].castShadow = !undriven;
      }
    }
  }

  /** What each segment is drawn as right now ('ok', 'uncalibrated', 'disturbed', 'missing', 'undriven'). */
  drawnStatus() {
    return this.segments.map((s) => s.drawn);
  }

  dispose() {
    for (const s of this.segments) {
      s.holder.children[0].geometry.dispose();
      s.material.dispose();
    }
  }
}
