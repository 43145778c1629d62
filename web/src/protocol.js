// Reads the server's binary snapshot message (docs/viewer.md, "Snapshot message"). Offsets mirror
// apps/imucap/web/snapshot_codec.hpp; every value is little-endian.

export const SNAPSHOT_MAGIC = 0x4e534d49; // "IMSN"
export const SNAPSHOT_VERSION = 1;

const HEADER = 0;
const HARDWARE = 48;
const CALIBRATION = HARDWARE + 88;
const MESSAGE_SIZE = 160;
const LABEL_SIZE = 32;
const RECORDING = CALIBRATION + 8 + MESSAGE_SIZE;
const PATH_SIZE = 256;
const HANDS = RECORDING + 24 + PATH_SIZE + MESSAGE_SIZE;
const MAX_CONTACTS = 16;
const HAND_SIZE = 24 + LABEL_SIZE + 2 * MAX_CONTACTS;
const SEGMENTS = HANDS + 2 * HAND_SIZE;
const SEGMENT_SIZE = 44;
const OBJECT_SIZE = 36;

export const SegmentFlags = {
  present: 1 << 0,
  driven: 1 << 1,
  aligned: 1 << 2,
  gyroCalibrated: 1 << 3,
  magCalibrated: 1 << 4,
  magDisturbed: 1 << 5,
  atRest: 1 << 6,
  hasEnd: 1 << 7,
};

export const ObjectFlags = {
  grabbable: 1 << 0,
  heldLeft: 1 << 1,
  heldRight: 1 << 2,
  touched: 1 << 3,
  falling: 1 << 4,
};

export const LINK_PHASES = ['searching', 'claiming', 'connected', 'streaming', 'reconnecting', 'stopped', 'failed', 'replay'];
export const CALIBRATION_STEPS = ['gyro', 'mag', 'tpose', 'npose'];
export const CALIBRATION_PHASES = ['idle', 'running', 'done', 'failed'];
export const NODE_HEALTH = ['ok', 'not fitted', 'not responding', 'saturated', 'fault'];
/** The node health of a channel with no sensor fitted (a partial suit). */
export const NODE_HEALTH_NOT_FITTED = 1;

const decoder = new TextDecoder();

function text(bytes, offset, size) {
  const view = bytes.subarray(offset, offset + size);
  let end = view.indexOf(0);
  if (end < 0) end = size;
  return decoder.decode(view.subarray(0, end));
}

function vec3(dv, at) {
  return [dv.getFloat32(at, true), dv.getFloat32(at + 4, true), dv.getFloat32(at + 8, true)];
}

function quat(dv, at) {
  return [dv.getFloat32(at, true), dv.getFloat32(at + 4, true), dv.getFloat32(at + 8, true), dv.getFloat32(at + 12, true)];
}

/** The byte size of a message with that many nodes and objects. */
export function messageSize(nodeCount, objectCount) {
  return SEGMENTS + nodeCount * SEGMENT_SIZE + objectCount * OBJECT_SIZE;
}

/** Decodes one snapshot message (an ArrayBuffer); throws on a wrong magic, version or size. */
export function decodeSnapshot(buffer) {
  const dv = new DataView(buffer);
  const bytes = new Uint8Array(buffer);
  if (buffer.byteLength < SEGMENTS) throw new Error(`snapshot too short (${buffer.byteLength} bytes)`);
  const magic = dv.getUint32(HEADER, true);
  if (magic !== SNAPSHOT_MAGIC) throw new Error(`not a snapshot (magic 0x${magic.toString(16)})`);
  const version = dv.getUint16(4, true);
  if (version !== SNAPSHOT_VERSION) throw new Error(`snapshot version ${version}, this viewer reads ${SNAPSHOT_VERSION}`);
  const nodeCount = dv.getUint16(6, true);
  const objectCount = dv.getUint16(8, true);
  if (buffer.byteLength !== messageSize(nodeCount, objectCount)) {
    throw new Error(`snapshot of ${buffer.byteLength} bytes, expected ${messageSize(nodeCount, objectCount)}`);
  }
  const h = HARDWARE;
  const hardware = {
    phase: LINK_PHASES[dv.getUint8(h)] ?? 'unknown',
    batteryPercent: dv.getUint8(h + 1),
    charging: dv.getUint8(h + 2) !== 0,
    wifiRssiDbm: dv.getInt8(h + 3),
    sampleRateHz: dv.getUint16(h + 4, true),
    nodesOk: dv.getUint8(h + 6),
    frameRateHz: dv.getFloat32(h + 8, true),
    boardTempC: dv.getFloat32(h + 12, true),
    rttMs: dv.getFloat32(h + 16, true),
    deviceId: dv.getUint32(h + 24, true) * 2 ** 32 + dv.getUint32(h + 20, true),
    framesReceived: dv.getFloat64(h + 32, true),
    framesLost: dv.getFloat64(h + 40, true),
    reconnects: dv.getFloat64(h + 48, true),
    deviceName: text(bytes, h + 56, LABEL_SIZE),
  };
  const c = CALIBRATION;
  const calibration = {
    step: CALIBRATION_STEPS[dv.getUint8(c)] ?? 'unknown',
    phase: CALIBRATION_PHASES[dv.getUint8(c + 1)] ?? 'unknown',
    aligned: dv.getUint8(c + 2) !== 0,
    progress: dv.getFloat32(c + 4, true),
    message: text(bytes, c + 8, MESSAGE_SIZE),
  };
  const r = RECORDING;
  const recording = {
    active: dv.getUint8(r) !== 0,
    frames: dv.getFloat64(r + 8, true),
    bytes: dv.getFloat64(r + 16, true),
    path: text(bytes, r + 24, PATH_SIZE),
    error: text(bytes, r + 24 + PATH_SIZE, MESSAGE_SIZE),
  };
  const hands = [];
  for (let i = 0; i < 2; i++) {
    const o = HANDS + i * HAND_SIZE;
    const count = dv.getUint8(o + 3);
    const contacts = [];
    for (let k = 0; k < count && k < MAX_CONTACTS; k++) contacts.push(dv.getInt16(o + 24 + LABEL_SIZE + 2 * k, true));
    hands.push({
      present: dv.getUint8(o) !== 0,
      gesture: dv.getInt8(o + 1),
      rawGesture: dv.getInt8(o + 2),
      confidence: dv.getFloat32(o + 4, true),
      palm: vec3(dv, o + 8),
      holding: dv.getInt16(o + 20, true),
      label: text(bytes, o + 24, LABEL_SIZE),
      contacts,
    });
  }
  const segments = new Array(nodeCount);
  for (let i = 0; i < nodeCount; i++) {
    const o = SEGMENTS + i * SEGMENT_SIZE;
    segments[i] = {
      q: quat(dv, o),
      joint: vec3(dv, o + 16),
      end: vec3(dv, o + 28),
      flags: dv.getUint16(o + 40, true),
      health: dv.getUint8(o + 42),
      channel: dv.getInt8(o + 43),
    };
  }
  const objects = new Array(objectCount);
  const objectsAt = SEGMENTS + nodeCount * SEGMENT_SIZE;
  for (let i = 0; i < objectCount; i++) {
    const o = objectsAt + i * OBJECT_SIZE;
    objects[i] = {
      position: vec3(dv, o),
      q: quat(dv, o + 12),
      boundingRadius: dv.getFloat32(o + 28, true),
      flags: dv.getUint8(o + 32),
    };
  }
  return {
    sequence: dv.getUint32(12, true),
    frameIndex: dv.getFloat64(16, true),
    tS: dv.getFloat64(24, true),
    root: vec3(dv, 32),
    ageMs: dv.getFloat32(44, true),
    hardware,
    calibration,
    recording,
    hands,
    segments,
    objects,
  };
}
