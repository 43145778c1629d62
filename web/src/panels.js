// The panels around the 3D view: suit status, calibration, recording, hands, scene objects and the sensor table
// (a node without a sensor fitted shows "not fitted" there, its segment follows the undriven rule).
import { segmentStatus } from './avatar.js';
import { NODE_HEALTH, ObjectFlags, SegmentFlags } from './protocol.js';

const $ = (id) => document.getElementById(id);

function setText(el, text) {
  if (el.textContent !== text) el.textContent = text;
}

function formatBytes(n) {
  if (n < 1024) return `${n} B`;
  if (n < 1024 * 1024) return `${(n / 1024).toFixed(1)} KiB`;
  return `${(n / (1024 * 1024)).toFixed(1)} MiB`;
}

const STEP_NAMES = { gyro: 'Gyro', mag: 'Magnetometer', tpose: 'T-pose', npose: 'N-pose' };

export class Panels {
  constructor() {
    this.description = null;
    this.sensorRows = [];
    $('sensors-toggle').addEventListener('click', () => $('sensors-body').classList.toggle('collapsed'));
  }

  setDescription(description) {
    this.description = description;
    setText($('source'), description.source === 'simulator' ? 'simulated suit' : 'suit');
    $('rec-export').hidden = !description.commands?.export_bvh;
    const body = $('sensors-table');
    body.textContent = '';
    this.sensorRows = description.nodes.map((node) => {
      const row = document.createElement('tr');
      const cells = [];
      for (let k = 0; k < 7; k++) {
        const td = document.createElement('td');
        row.appendChild(td);
        cells.push(td);
      }
      cells[0].textContent = node.name.replaceAll('_', ' ');
      body.appendChild(row);
      return cells;
    });
    const list = $('objects');
    list.textContent = '';
    const objects = description.scene?.objects ?? [];
    if (objects.length === 0) {
      const li = document.createElement('li');
      li.className = 'muted';
      li.textContent = 'no objects';
      list.appendChild(li);
    }
    this.objectRows = objects.map((obj) => {
      const li = document.createElement('li');
      const name = document.createElement('span');
      name.textContent = obj.id + (obj.grabbable ? '' : ' (fixed)');
      const state = document.createElement('span');
      state.className = 'state';
      li.append(name, state);
      list.appendChild(li);
      return state;
    });
  }

  setConnected(connected) {
    const pill = $('connection');
    pill.textContent = connected ? 'connected' : 'disconnected';
    pill.className = `pill ${connected ? 'pill-good' : 'pill-bad'}`;
  }

  update(s) {
    const hw = s.hardware;
    setText($('device-name'), hw.deviceName || (hw.deviceId ? `0x${hw.deviceId.toString(16).toUpperCase()}` : 'no suit'));
    setText($('hw-phase'), hw.phase);
    setText($('hw-battery'), `${hw.batteryPercent}%${hw.charging ? ' charging' : ''}`);
    $('hw-battery-bar').style.width = `${Math.min(100, hw.batteryPercent)}%`;
    $('hw-battery-bar').style.background = hw.batteryPercent < 15 ? 'var(--bad)' : hw.batteryPercent < 35 ? 'var(--warn)' : 'var(--good)';
    setText($('hw-rate'), `${hw.frameRateHz.toFixed(0)} / ${hw.sampleRateHz} Hz`);
    const lostPct = hw.framesReceived + hw.framesLost > 0 ? (100 * hw.framesLost) / (hw.framesReceived + hw.framesLost) : 0;
    setText($('hw-lost'), `${hw.framesLost} (${lostPct.toFixed(2)}%)`);
    setText($('hw-rtt'), `${hw.rttMs.toFixed(1)} ms`);
    setText($('hw-rssi'), hw.wifiRssiDbm ? `${hw.wifiRssiDbm} dBm` : '–');
    setText($('hw-temp'), `${hw.boardTempC.toFixed(1)} °C`);

    const cal = s.calibration;
    $('cal-progress').style.width = `${cal.phase === 'running' ? Math.round(cal.progress * 100) : cal.phase === 'done' ? 100 : 0}%`;
    const step = STEP_NAMES[cal.step] ?? cal.step;
    const status = cal.phase === 'idle' ? 'idle' : `${step}: ${cal.phase}${cal.message ? ` – ${cal.message}` : ''}`;
    setText($('cal-status'), status);
    $('cal-status').classList.toggle('error', cal.phase === 'failed');
    const aligned = $('cal-aligned');
    setText(aligned, cal.aligned ? 'aligned' : 'not aligned');
    aligned.classList.toggle('on', cal.aligned);
    for (const button of document.querySelectorAll('[data-calibrate]')) {
      button.classList.toggle('busy', cal.phase === 'running' && cal.step === button.dataset.calibrate);
    }

    const rec = s.recording;
    const badge = $('rec-badge');
    setText(badge, rec.active ? 'recording' : 'off');
    badge.classList.toggle('rec', rec.active);
    const recText = rec.error
      ? rec.error
      : rec.active || rec.path
        ? `${rec.active ? '' : 'last: '}${rec.path} · ${rec.frames} frames · ${formatBytes(rec.bytes)}`
        : 'not recording';
    setText($('rec-status'), recText);
    $('rec-status').classList.toggle('error', !!rec.error);
    $('rec-start').disabled = rec.active;
    $('rec-stop').disabled = !rec.active;

    const objects = this.description?.scene?.objects ?? [];
    s.hands.forEach((hand, i) => {
      const el = $(`hand-${i}`);
      setText(el.querySelector('.gesture'), hand.present ? hand.label || 'none' : 'no glove');
      let detail = hand.present ? `raw ${hand.rawGesture >= 0 ? (this.description?.gestures?.[hand.rawGesture] ?? hand.rawGesture) : 'none'} · ${(hand.confidence * 100).toFixed(0)}%` : '–';
      if (hand.holding >= 0) detail = `holding ${objects[hand.holding]?.id ?? `#${hand.holding}`}`;
      else if (hand.contacts.length > 0) detail = `touching ${hand.contacts.map((c) => objects[c]?.id ?? `#${c}`).join(', ')}`;
      setText(el.querySelector('.detail'), detail);
      el.classList.toggle('holding', hand.holding >= 0);
    });

    (this.objectRows ?? []).forEach((cell, i) => {
      const o = s.objects[i];
      if (!o) return;
      let state = 'resting';
      let cls = 'state';
      if (o.flags & ObjectFlags.heldLeft) [state, cls] = ['held (left)', 'state held'];
      else if (o.flags & ObjectFlags.heldRight) [state, cls] = ['held (right)', 'state held'];
      else if (o.flags & ObjectFlags.touched) [state, cls] = ['touched', 'state touched'];
      else if (o.flags & ObjectFlags.falling) state = 'falling';
      setText(cell, state);
      if (cell.className !== cls) cell.className = cls;
    });

    let present = 0;
    let disturbed = 0;
    let unfitted = 0;
    const put = (cell, text, cls) => {
      setText(cell, text);
      if (cell.className !== cls) cell.className = cls;
    };
    this.sensorRows.forEach((cells, i) => {
      const seg = s.segments[i];
      if (!seg) return;
      const f = seg.flags;
      const row = cells[0].parentElement;
      const fitted = segmentStatus(f, seg.health, seg.channel) !== 'undriven';
      if (row.classList.contains('unfitted') === fitted) row.classList.toggle('unfitted', !fitted);
      put(cells[1], seg.channel >= 0 ? String(seg.channel) : '–', '');
      if (!fitted) {
        // No sensor on this node: the segment follows the undriven rule; the sensor's columns do not apply.
        unfitted++;
        put(cells[2], 'not fitted', 'unfitted');
        for (let k = 3; k < 7; k++) put(cells[k], '–', 'no');
        return;
      }
      const ok = (f & SegmentFlags.present) !== 0 && seg.health === 0;
      if (ok) present++;
      if (f & SegmentFlags.magDisturbed) disturbed++;
      put(cells[2], ok ? 'ok' : NODE_HEALTH[seg.health] && seg.health !== 0 ? NODE_HEALTH[seg.health] : 'no data', ok ? 'yes' : 'bad');
      put(cells[3], f & SegmentFlags.gyroCalibrated ? 'yes' : 'no', f & SegmentFlags.gyroCalibrated ? 'yes' : 'no');
      put(cells[4], f & SegmentFlags.magCalibrated ? 'yes' : 'no', f & SegmentFlags.magCalibrated ? 'yes' : 'no');
      put(cells[5], f & SegmentFlags.aligned ? 'yes' : 'no', f & SegmentFlags.aligned ? 'yes' : 'no');
      put(cells[6], f & SegmentFlags.magDisturbed ? 'disturbed' : 'clean', f & SegmentFlags.magDisturbed ? 'warn' : 'no');
    });
    const fittedCount = s.segments.length - unfitted;
    setText($('sensors-summary'), `${present}/${fittedCount} reporting${unfitted ? ` · ${unfitted} not fitted` : ''}${disturbed ? ` · ${disturbed} disturbed` : ''}`);
    setText($('hw-nodes'), `${hw.nodesOk} / ${fittedCount} ok${unfitted ? ` · ${unfitted} not fitted` : ''}`);
  }
}

/** A short message at the bottom of the page. */
export function toast(text, isError = false) {
  const el = document.createElement('div');
  el.className = `toast${isError ? ' error' : ''}`;
  el.textContent = text;
  $('toasts').appendChild(el);
  setTimeout(() => el.remove(), isError ? 6000 : 3500);
}
