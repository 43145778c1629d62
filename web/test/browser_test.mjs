// The viewer in a real headless Chromium (Debian's /usr/bin/chromium, driven by playwright-core) against
// `imucap demo --port 0`, checking what a person would:
//
// 1. The full suit: the page loads without console errors, poses arrive at 30 or more per second and are drawn, the
//    demo calibrates itself, every segment is driven by its sensor, the buttons reach the session (recording starts
//    and stops and its file exists, the BVH export runs, a calibration step pressed during the performance gets its
//    reply and shows in a later snapshot), the screenshot shows the avatar, and the demo ends cleanly on Ctrl-C.
// 2. `imucap demo --config upper`: the leg segments are marked undriven and drawn so (translucent grey), the sensor
//    table says "not fitted" for their sensors, the arm segments are driven, the legend names the undriven style,
//    the partial suit calibrates itself, and the screenshot shows it.
//
// Every wait is for a condition, with a generous timeout; the demo runs until the test ends it.
//
//   node test/browser_test.mjs --imucap PATH/TO/imucap --out DIR [--chromium /usr/bin/chromium]
//
// Writes DIR/viewer.png, DIR/viewer_upper.png, DIR/browser_test.json (rates and timings) and the demos' output
// (DIR/demo.log, DIR/demo_upper.log).
// Exit codes: 0 passed, 1 failed, 77 skipped (no Chromium on this machine).
import { spawn } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, resolve } from 'node:path';

const args = Object.fromEntries(
  process.argv.slice(2).reduce((pairs, arg, i, all) => {
    if (arg.startsWith('--')) pairs.push([arg.slice(2), all[i + 1]]);
    return pairs;
  }, []),
);
const imucap = args.imucap;
const outDir = resolve(args.out ?? '.');
const chromiumPath = args.chromium ?? '/usr/bin/chromium';
const SKIP = 77;

if (!imucap || !existsSync(imucap)) {
  console.error(`browser test: the imucap binary '${imucap}' does not exist (--imucap PATH)`);
  process.exit(1);
}
if (!existsSync(chromiumPath)) {
  console.log(`SKIP: no Chromium at ${chromiumPath}; install Debian's 'chromium' (scripts/bootstrap does) to run this test`);
  process.exit(SKIP);
}
const { chromium } = await import('playwright-core');

const results = [];
function check(name, ok, detail = '') {
  results.push({ name, ok });
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${name}${detail ? `: ${detail}` : ''}`);
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
const began = Date.now();
const elapsed = () => `${((Date.now() - began) / 1000).toFixed(1)} s`;
const timings = {};

async function until(what, condition, timeoutMs) {
  const end = Date.now() + timeoutMs;
  while (Date.now() < end) {
    const value = await condition();
    if (value) return value;
    await sleep(100);
  }
  throw new Error(`timed out after ${timeoutMs / 1000} s waiting for ${what}`);
}
const orNull = (promise) => promise.catch(() => null);

// The demo runs until the test sends SIGINT; --duration only bounds a demo whose test was killed.
const DEMO_SAFETY_DURATION_S = '1200';

/** Starts `imucap demo --port 0 ...extra` in a fresh folder (where its recordings go); its output goes to `log`. */
function startDemo(extra, log) {
  const workDir = mkdtempSync(join(tmpdir(), 'imucap-browser-'));
  const child = spawn(imucap, ['demo', '--port', '0', '--no-browser-hint', '--duration', DEMO_SAFETY_DURATION_S, ...extra], {
    cwd: workDir,
    stdio: ['ignore', 'pipe', 'pipe'],
  });
  const demo = { child, workDir, output: '', exited: null, args: extra };
  child.stdout.on('data', (d) => (demo.output += d));
  child.stderr.on('data', (d) => (demo.output += d));
  child.on('exit', (code, signal) => (demo.exited = { code, signal }));
  demo.url = () =>
    until(
      'the demo to print its address',
      () => {
        if (demo.exited) throw new Error(`imucap demo exited (${JSON.stringify(demo.exited)}):\n${demo.output}`);
        return demo.output.match(/http:\/\/127\.0\.0\.1:\d+\//)?.[0];
      },
      90_000,
    );
  /** Ctrl-C; resolves with how it exited ({code, signal}, or null when it had to be killed). */
  demo.stop = async () => {
    if (!demo.exited) child.kill('SIGINT');
    const exited = await orNull(until('the demo to exit', () => demo.exited, 30_000));
    if (!exited) child.kill('SIGKILL');
    writeFileSync(log, demo.output);
    rmSync(workDir, { recursive: true, force: true });
    return exited;
  };
  return demo;
}

/** A page on the viewer, with its console errors, the WebSocket replies it received and a count of snapshots. */
async function openViewer(browser, url) {
  const page = await browser.newPage({ viewport: { width: 1440, height: 900 } });
  const viewer = { page, consoleErrors: [], replies: [], binaryFrames: 0 };
  page.on('console', (m) => {
    if (m.type() === 'error') viewer.consoleErrors.push(m.text());
  });
  page.on('pageerror', (e) => viewer.consoleErrors.push(String(e)));
  page.on('websocket', (ws) => {
    ws.on('framereceived', (frame) => {
      if (typeof frame.payload === 'string') {
        const message = JSON.parse(frame.payload);
        if (message.type === 'reply') viewer.replies.push(message);
      } else {
        viewer.binaryFrames++;
      }
    });
  });
  viewer.stats = () => page.evaluate(() => window.imucapViewer?.stats ?? null);
  /** Clicks `selector` and waits for the reply to the command the click sent. */
  viewer.press = async (selector, timeoutMs) => {
    const from = viewer.replies.length;
    await page.click(selector);
    return orNull(until(`the reply to ${selector}`, () => viewer.replies.slice(from).find((r) => r.ok !== undefined), timeoutMs));
  };
  await page.goto(url, { waitUntil: 'load' });
  await until('the description and the first solved snapshots', async () => {
    const s = await viewer.stats();
    return s && s.descriptions >= 1 && s.snapshots >= 5 && s.lastFrameIndex > 0;
  }, 60_000);
  return viewer;
}

/** The share of lit pixels (the avatar's light segments on the dark background) and how many colours. */
async function screenshot(page, file) {
  await page.screenshot({ path: file });
  return page.evaluate(() => {
    const canvas = document.querySelector('#viewport canvas');
    const copy = document.createElement('canvas');
    copy.width = canvas.width;
    copy.height = canvas.height;
    const ctx = copy.getContext('2d');
    ctx.drawImage(canvas, 0, 0);
    const data = ctx.getImageData(0, 0, copy.width, copy.height).data;
    let light = 0;
    const distinct = new Set();
    for (let i = 0; i < data.length; i += 4) {
      const lum = 0.2126 * data[i] + 0.7152 * data[i + 1] + 0.0722 * data[i + 2];
      if (lum > 110) light++;
      if (i % 64 === 0) distinct.add((data[i] >> 4) * 256 + (data[i + 1] >> 4) * 16 + (data[i + 2] >> 4));
    }
    return { share: light / (data.length / 4), colours: distinct.size };
  });
}

const DRIVEN = 1 << 1; // SegmentFlags.driven (web/src/protocol.js)
const LEGS = ['left_thigh', 'left_shank', 'left_foot', 'right_thigh', 'right_shank', 'right_foot'];
const ARMS = ['left_shoulder', 'left_upper_arm', 'left_forearm', 'left_hand', 'right_shoulder', 'right_upper_arm', 'right_forearm', 'right_hand'];

/** Per node name: driven (the snapshot's flag), drawn (the avatar's style) and the sensor table's link cell. */
async function segmentStates(viewer) {
  return viewer.page.evaluate((drivenBit) => {
    const s = window.imucapViewer.stats;
    const rows = [...document.querySelectorAll('#sensors-table tr')];
    return Object.fromEntries(
      s.nodes.map((name, i) => [
        name,
        {
          driven: (s.segments[i].flags & drivenBit) !== 0,
          health: s.segments[i].health,
          drawn: s.drawn[i],
          link: rows[i]?.children[2]?.textContent ?? '',
        },
      ]),
    );
  }, DRIVEN);
}

const summary = (states, names) => names.map((n) => `${n} ${states[n]?.driven ? 'driven' : 'undriven'}/${states[n]?.drawn}/${states[n]?.link}`).join(', ');

// ---- 1. the full suit ----------------------------------------------------------------------------------------
async function fullSuit(browser) {
  const demo = startDemo([], join(outDir, 'demo.log'));
  let viewer = null;
  try {
    const url = await demo.url();
    console.log(`demo at ${url} (${elapsed()})`);
    viewer = await openViewer(browser, url);
    check('the page loads and connects', true, elapsed());
    const { page } = viewer;

    // Pose rate: WebSocket messages and drawn pose updates over 5 s.
    const before = { frames: viewer.binaryFrames, s: await viewer.stats(), t: Date.now() };
    await sleep(5000);
    const after = { frames: viewer.binaryFrames, s: await viewer.stats(), t: Date.now() };
    const seconds = (after.t - before.t) / 1000;
    timings.messageRate = (after.frames - before.frames) / seconds;
    timings.renderedRate = (after.s.posesRendered - before.s.posesRendered) / seconds;
    timings.fps = (after.s.frames - before.s.frames) / seconds;
    timings.quality = after.s.quality;
    check('poses arrive at >= 30 per second', timings.messageRate >= 30,
      `${timings.messageRate.toFixed(1)} snapshots/s received, ${timings.renderedRate.toFixed(1)} pose updates/s drawn, ` +
        `${timings.fps.toFixed(1)} fps (${after.s.quality.low ? after.s.quality.reason : 'full quality'}: ${after.s.quality.renderer})`);
    // Drawing speed depends on the GPU; headless Chromium renders in software, so the page must keep drawing new
    // poses, and the rate is reported.
    check('the page draws new poses', timings.renderedRate > 0, `${timings.renderedRate.toFixed(1)}/s`);

    // The demo's own calibration (gyro, mag, T-pose) during the routine it starts with; the buttons are pressed
    // after it, during the performance.
    const aligned = await orNull(until('the demo calibration (T-pose alignment)', async () => (await viewer.stats()).calibration?.aligned, 150_000));
    timings.alignedAt_s = (Date.now() - began) / 1000;
    const calibration = (await viewer.stats()).calibration;
    check('the demo calibrates itself (gyro, mag, T-pose)', !!aligned, `${calibration?.step} ${calibration?.phase}: ${calibration?.message}`);
    const states = await segmentStates(viewer);
    const undriven = Object.keys(states).filter((n) => !states[n].driven || states[n].drawn === 'undriven' || states[n].link === 'not fitted');
    check('the full suit drives every segment', undriven.length === 0, undriven.length ? summary(states, undriven) : `${Object.keys(states).length} segments`);

    // Recording: Start, the recording shows in later snapshots; Stop, it ends and its file is there; Export BVH.
    const lastRecording = () => page.evaluate(() => window.imucapViewer.stats.recording);
    const startReply = await viewer.press('#rec-start', 20_000);
    const started = startReply?.ok
      ? await orNull(until('the recording to show in a snapshot', async () => {
        const r = await lastRecording();
        return r && r.active && r.frames > 0 ? r : null;
      }, 20_000))
      : null;
    check('Start recording reaches the session', !!started,
      started ? `${started.frames} frames to ${started.path}` : `reply ${JSON.stringify(startReply)}, last snapshot ${JSON.stringify(await lastRecording())}`);
    const stopReply = await viewer.press('#rec-stop', 20_000);
    const stopped = stopReply?.ok
      ? await orNull(until('the recording to stop', async () => {
        const r = await lastRecording();
        return r && !r.active ? r : null;
      }, 20_000))
      : null;
    check('Stop recording reaches the session', !!stopped, stopped ? stopped.path : `reply ${JSON.stringify(stopReply)}`);
    const file = stopReply?.result?.path;
    check('the recording file exists', !!file && existsSync(file), file ?? 'no path');
    const exported = await viewer.press('#rec-export', 60_000);
    const bvh = exported?.result?.path;
    check('Export BVH writes the last recording as BVH', !!exported?.ok && !!bvh && bvh.endsWith('.bvh') && existsSync(bvh), exported ? JSON.stringify(exported) : 'no reply');

    // A calibration button during the performance: the session's reply, then the step in a later snapshot.
    const reply = await viewer.press('[data-calibrate="gyro"]', 20_000);
    check('Calibrate gyro gets the session\'s reply', !!reply?.ok, reply ? JSON.stringify(reply) : 'no reply');
    const seen = reply?.ok
      ? await orNull(until('a snapshot with the gyro step', async () => {
        const c = (await viewer.stats()).calibration;
        return c && c.step === 'gyro' && c.phase !== 'idle' ? c : null;
      }, 20_000))
      : null;
    check('the gyro step shows in a later snapshot', !!seen, seen ? `${seen.phase}${seen.message ? `: ${seen.message}` : ''}` : 'not seen');

    await sleep(1500);
    const shot = join(outDir, 'viewer.png');
    const pixels = await screenshot(page, shot);
    check('the screenshot shows the avatar', pixels.share > 0.004 && pixels.colours > 20, `${(pixels.share * 100).toFixed(2)}% lit pixels, ${pixels.colours} colours, saved to ${shot}`);
    check('no console errors', viewer.consoleErrors.length === 0, viewer.consoleErrors.join(' | '));
  } finally {
    if (viewer) await viewer.page.close().catch(() => {});
    const exited = await demo.stop();
    check('the demo ends on Ctrl-C with exit code 0', exited?.code === 0, JSON.stringify(exited));
    if (results.some((r) => !r.ok)) console.log(`--- imucap demo output ---\n${demo.output.slice(-6000)}`);
  }
}

// ---- 2. a partial suit: the upper body and the gloves --------------------------------------------------------
async function upperSuit(browser) {
  const failedBefore = results.filter((r) => !r.ok).length;
  const demo = startDemo(['--config', 'upper'], join(outDir, 'demo_upper.log'));
  let viewer = null;
  try {
    const url = await demo.url();
    console.log(`demo --config upper at ${url} (${elapsed()})`);
    viewer = await openViewer(browser, url);
    // The suit's status says which channels have no sensor; the page shows it once it has drawn a pose after.
    const states = await orNull(until('the legs to show as not fitted', async () => {
      const s = await segmentStates(viewer);
      return LEGS.every((n) => s[n].link === 'not fitted' && s[n].drawn === 'undriven') ? s : null;
    }, 60_000)) ?? (await segmentStates(viewer));
    check('--config upper: the leg segments are undriven and drawn so', LEGS.every((n) => !states[n].driven && states[n].drawn === 'undriven'), summary(states, LEGS));
    check('--config upper: the sensor table says "not fitted" for the legs', LEGS.every((n) => states[n].link === 'not fitted'), LEGS.map((n) => states[n].link).join(', '));
    check('--config upper: the arm segments are driven', ARMS.every((n) => states[n].driven && states[n].drawn !== 'undriven' && states[n].link !== 'not fitted'), summary(states, ARMS));
    const legend = await viewer.page.evaluate(() => {
      const dot = document.querySelector('.legend .dot.undriven');
      return dot && dot.offsetParent !== null ? dot.parentElement.textContent.trim() : '';
    });
    check('the legend shows the undriven style', legend.includes('not fitted'), legend || 'not in the legend');
    const summaryText = await viewer.page.evaluate(() => document.getElementById('sensors-summary').textContent);
    check('the sensor summary counts the sensors not fitted', summaryText.includes('6 not fitted'), summaryText);

    // The partial suit calibrates end to end; the screenshot then shows the aligned upper body over the legs that
    // hang by the undriven rule.
    const aligned = await orNull(until('the demo calibration (T-pose alignment)', async () => (await viewer.stats()).calibration?.aligned, 150_000));
    const calibration = (await viewer.stats()).calibration;
    check('--config upper: the demo calibrates itself', !!aligned, `${calibration?.step} ${calibration?.phase}: ${calibration?.message}`);
    await sleep(1500);
    const shot = join(outDir, 'viewer_upper.png');
    const pixels = await screenshot(viewer.page, shot);
    check('--config upper: the screenshot shows the avatar', pixels.share > 0.002 && pixels.colours > 20, `${(pixels.share * 100).toFixed(2)}% lit pixels, ${pixels.colours} colours, saved to ${shot}`);
    check('--config upper: no console errors', viewer.consoleErrors.length === 0, viewer.consoleErrors.join(' | '));
  } finally {
    if (viewer) await viewer.page.close().catch(() => {});
    await demo.stop();
    if (results.filter((r) => !r.ok).length > failedBefore) console.log(`--- imucap demo --config upper output ---\n${demo.output.slice(-4000)}`);
  }
}

// ---- the run ---------------------------------------------------------------------------------------------------
mkdirSync(outDir, { recursive: true });
let browser = null;
let failure = null;
try {
  browser = await chromium.launch({
    executablePath: chromiumPath,
    headless: true,
    args: [
      '--no-sandbox',
      '--disable-gpu',
      '--disable-quic',
      '--no-first-run',
      '--disable-background-networking',
      '--disable-component-update',
      '--disable-sync',
      '--enable-unsafe-swiftshader',
    ],
  });
  await fullSuit(browser);
  timings.fullSuit_s = (Date.now() - began) / 1000;
  await upperSuit(browser);
} catch (e) {
  failure = e;
  console.log(`FAIL ${e.message}`);
} finally {
  if (browser) await browser.close().catch(() => {});
}
timings.total_s = (Date.now() - began) / 1000;
writeFileSync(join(outDir, 'browser_test.json'), JSON.stringify(timings, null, 2));

const failed = results.filter((r) => !r.ok).length + (failure ? 1 : 0);
console.log(`${results.filter((r) => r.ok).length} passed, ${failed} failed in ${elapsed()}`);
process.exit(failed > 0 ? 1 : 0);
