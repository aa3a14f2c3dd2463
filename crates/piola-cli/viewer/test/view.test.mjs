// The viewer in headless Chromium (docs/viewer.md), run by .ci/run:
//
//   PIOLA_BIN=target/release/piola PIOLA_VIEW_DIR=target/ci-demo \
//   PIOLA_VIEW_SCENE=scenes/rigid-box-on-soft-block.json node test/view.test.mjs
//
// Recording: the page draws the bodies (pixels differ from the empty scene
// inside the bodies' screen box, and barely outside it), two frames differ,
// a scrub request returns the frame's positions bitwise as frames.bin holds
// them, contacts come with unit normals and are drawn, rigid frames are
// drawn for every moving body, and the page logs no
// error. Live: running, frames arrive until Pause, after which none does;
// reset returns frame 0 bitwise; one step adds exactly one frame
// 1/frame_rate later; a drag with the mouse lifts a rigid body above where
// it is without the drag. PIOLA_VIEW_SHOTS=DIR keeps the screenshots.

import assert from 'node:assert/strict';
import { spawn } from 'node:child_process';
import fs from 'node:fs';
import path from 'node:path';
import { chromium } from 'playwright-core';
import { PNG } from 'pngjs';

const PIOLA = process.env.PIOLA_BIN;
const DIR = process.env.PIOLA_VIEW_DIR;
const SCENE = process.env.PIOLA_VIEW_SCENE;
const SHOTS = process.env.PIOLA_VIEW_SHOTS;
const BROWSER = process.env.CHROMIUM || '/usr/bin/chromium';
assert.ok(PIOLA && DIR && SCENE, 'set PIOLA_BIN, PIOLA_VIEW_DIR and PIOLA_VIEW_SCENE');

// Flags for a sandboxed machine with no GPU and no network: WebGL through
// SwiftShader, no background connections.
const FLAGS = [
  '--no-sandbox', '--disable-gpu', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
  '--disable-quic', '--no-first-run', '--disable-background-networking',
  '--disable-component-update', '--disable-sync',
];
// A channel differing by more than this counts a pixel as changed (PNG is
// lossless; this only ignores the last bit of anti-aliasing noise).
const CHANNEL_TOLERANCE = 8;

function startViewer(args) {
  return new Promise((resolve, reject) => {
    const child = spawn(PIOLA, ['view', ...args, '--port', '0'], { stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '';
    let err = '';
    child.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/http:\/\/127\.0\.0\.1:(\d+)\//);
      if (m) resolve({ child, url: m[0] });
    });
    child.stderr.on('data', (d) => { err += d; });
    child.on('exit', (code) => reject(new Error(`piola view ${args.join(' ')} exited ${code}: ${err}`)));
  });
}

async function openPage(browser, url) {
  const page = await browser.newPage({ viewport: { width: 960, height: 720 } });
  const errors = [];
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('requestfailed', (r) => errors.push(`${r.url()}: ${r.failure()?.errorText}`));
  await page.goto(url);
  await page.waitForFunction(() => window.piola && window.piola.ready, null, { timeout: 60000 });
  return { page, errors };
}

async function shot(page, name) {
  const bytes = await page.locator('#canvas').screenshot();
  if (SHOTS) fs.writeFileSync(path.join(SHOTS, `${name}.png`), bytes);
  return PNG.sync.read(bytes);
}

// The pixels that differ between two screenshots of the same size: count,
// and count inside `box` (CSS pixels; the screenshots are at scale 1).
function difference(a, b, box, margin = 3) {
  assert.equal(a.width, b.width);
  assert.equal(a.height, b.height);
  let [changed, inside] = [0, 0];
  for (let y = 0; y < a.height; y++) {
    for (let x = 0; x < a.width; x++) {
      const i = 4 * (y * a.width + x);
      if ([0, 1, 2].some((c) => Math.abs(a.data[i + c] - b.data[i + c]) > CHANNEL_TOLERANCE)) {
        changed++;
        if (box && x >= box[0] - margin && x <= box[2] + margin && y >= box[1] - margin && y <= box[3] + margin) inside++;
      }
    }
  }
  return { changed, inside, total: a.width * a.height };
}

// frames.bin: tag, D, body count, (nodes, elements) per body, rigid count,
// then equal-sized frames of f64 (time, positions, activations, rigid states).
function frameRecord(dir) {
  const bytes = fs.readFileSync(path.join(dir, 'frames.bin'));
  assert.equal(bytes.subarray(0, 8).toString('latin1'), 'PIOLAFR2');
  const u64 = (at) => Number(bytes.readBigUInt64LE(at));
  const dimension = u64(8);
  const bodies = [];
  for (let b = 0; b < u64(16); b++) bodies.push({ nodes: u64(24 + 16 * b), elements: u64(32 + 16 * b) });
  const header = 24 + 16 * bodies.length + 8;
  return { bytes, dimension, bodies, header };
}

async function fetchFrame(url, k) {
  const response = await fetch(`${url}api/frame/${k}`);
  assert.equal(response.status, 200, `frame ${k}`);
  return Buffer.from(await response.arrayBuffer());
}

async function recording(browser) {
  const { child, url } = await startViewer([DIR]);
  try {
    const { page, errors } = await openPage(browser, url);
    const frames = await page.evaluate(() => window.piola.frameCount);
    assert.ok(frames >= 2, `${frames} frames`);
    const last = frames - 1;

    await page.evaluate(() => window.piola.setBodiesVisible(false));
    const empty = await shot(page, 'viewer-empty');
    await page.evaluate(() => window.piola.setBodiesVisible(true));
    await page.evaluate(() => window.piola.show(0));
    const first = await shot(page, 'viewer-first-frame');
    const box = await page.evaluate(() => window.piola.bodyScreenBox());
    const drawn = difference(empty, first, box);
    // The bodies cover more than 1% of the view, and what differs from the
    // empty scene lies in their box (the grid behind them is unchanged).
    assert.ok(drawn.changed > 0.01 * drawn.total, `bodies drawn over ${drawn.changed} pixels`);
    assert.ok(drawn.inside >= 0.99 * drawn.changed, `${drawn.changed - drawn.inside} changed pixels outside the bodies' box`);
    await page.evaluate((k) => window.piola.show(k), last);
    const end = await shot(page, 'viewer-last-frame');
    const moved = difference(first, end);
    assert.ok(moved.changed > 0.002 * moved.total, `the first and last frames differ in ${moved.changed} pixels`);

    // Scrub: the served positions are frames.bin's bits.
    const record = frameRecord(DIR);
    const scene = await (await fetch(`${url}api/scene`)).json();
    const frameBytes = (record.bytes.length - record.header) / frames;
    assert.ok(Number.isInteger(frameBytes), 'frames.bin holds whole frames');
    for (const k of [0, Math.floor(last / 2), last]) {
      const served = await fetchFrame(url, k);
      const at = record.header + k * frameBytes;
      assert.ok(served.subarray(0, 8).equals(record.bytes.subarray(at, at + 8)), `frame ${k} time`);
      let [offset, bodyAt] = [8, at + 8];
      scene.bodies.forEach((b, i) => {
        for (const n of b.nodes) {
          for (let c = 0; c < 3; c++) {
            const want = c < record.dimension ? record.bytes.subarray(bodyAt + 8 * (record.dimension * n + c), bodyAt + 8 * (record.dimension * n + c + 1)) : Buffer.alloc(8);
            assert.ok(served.subarray(offset, offset + 8).equals(want), `frame ${k} body ${i} node ${n} component ${c}`);
            offset += 8;
          }
        }
        bodyAt += 8 * (record.dimension * record.bodies[i].nodes + record.bodies[i].elements);
      });
      const shown = await page.evaluate(async (k) => Array.from(new Uint8Array((await window.piola.show(k)).bytes)), k);
      assert.ok(Buffer.from(shown).equals(served), `the page shows frame ${k} as served`);
    }
    // Contacts at the end (the ball at rest in the bowl): unit normals,
    // drawn when asked.
    const contacts = await (await fetch(`${url}api/contacts/${last}`)).json();
    assert.ok(contacts.length > 0, 'contacts at the last frame');
    for (const c of contacts) assert.ok(Math.abs(Math.hypot(c[3], c[4], c[5]) - 1) < 1e-9, `normal ${c}`);
    await page.check('#show-contacts');
    await page.waitForFunction((n) => window.piola.contactPoints.geometry.attributes.position?.count === n, contacts.length);
    await shot(page, 'viewer-contacts');
    await page.uncheck('#show-contacts');

    // Rigid frames: the axes of every moving rigid body, drawn over the same frame.
    await page.check('#show-frames');
    const axes = await page.evaluate(() => window.piola.axes.filter((a) => a && a.visible).length);
    assert.equal(axes, scene.rigid.filter((r) => r.motion !== 'static').length, 'one set of axes per moving body');
    const framed = difference(end, await shot(page, 'viewer-rigid-frames'));
    assert.ok(framed.changed > 100, `the axes cover ${framed.changed} pixels`);
    await page.uncheck('#show-frames');

    if (SHOTS) {
      await page.evaluate((k) => window.piola.show(k), Math.floor(last / 2));
      await page.screenshot({ path: path.join(SHOTS, 'viewer-page.png') });
    }
    assert.deepEqual(errors, [], 'the page logged errors');
    await page.close();
  } finally {
    child.kill();
  }
}

async function live(browser) {
  const { child, url } = await startViewer([SCENE]);
  try {
    const { page, errors } = await openPage(browser, url);
    const scene = await (await fetch(`${url}api/scene`)).json();
    const frame0 = await fetchFrame(url, 0);
    // Running: frames arrive and the page follows them; the Pause button stops it.
    await page.waitForFunction(() => window.piola.current >= 3, null, { timeout: 60000 });
    await page.click('#simulation-run');
    await page.waitForFunction(() => window.piola.status && !window.piola.status.running);
    const paused = (await (await fetch(`${url}api/status`)).json()).frames;
    await new Promise((r) => setTimeout(r, 1000));
    let status = await (await fetch(`${url}api/status`)).json();
    assert.equal(status.running, false);
    assert.equal(status.frames, paused, 'no frame after the pause');
    await shot(page, 'viewer-live-paused');

    // Reset: back to frame 0, bitwise, paused.
    await page.click('#simulation-reset');
    await page.waitForFunction(() => window.piola.frameCount === 1 && window.piola.current === 0);
    assert.ok((await fetchFrame(url, 0)).equals(frame0), 'reset returns frame 0');

    await page.click('#simulation-step');
    await page.waitForFunction(() => window.piola.current === 1);
    status = await (await fetch(`${url}api/status`)).json();
    assert.equal(status.frames, 2, 'one step adds one frame');
    // Equal steps over one frame: their sum is 1/rate to within rounding.
    assert.ok(Math.abs(status.time - 1 / scene.frame_rate) < 1e-12, `t = ${status.time}`);

    const r = scene.rigid.findIndex((b) => b.motion === 'dynamic');
    assert.ok(r >= 0, 'the live scene has a dynamic rigid body');
    const up = scene.up;
    const height = async () => (await page.evaluate((r) => window.piola.rigidCentre(r), r)).reduce((s, x, i) => s + x * up[i], 0);
    const steps = 10;
    const stepFrames = (n) => page.evaluate(async (n) => {
      for (let i = 0; i < n; i++) await fetch('/api/live/step', { method: 'POST' });
      const s = await (await fetch('/api/status')).json();
      await window.piola.show(s.frames - 1);
    }, n);

    // Without a drag: where the body is after `steps` more frames.
    await stepFrames(steps - 1);
    const free = await height();

    // Reset again, and the same frames with the mouse: shift + drag the
    // body 100 pixels up the screen after the first.
    await page.click('#simulation-reset');
    await page.waitForFunction(() => window.piola.frameCount === 1 && window.piola.current === 0);
    await stepFrames(1);
    const start = await height();
    const [x, y] = await page.evaluate((r) => window.piola.screenPoint(window.piola.rigidCentre(r)), r);
    const canvas = await page.locator('#canvas').boundingBox();
    await page.keyboard.down('Shift');
    await page.mouse.move(canvas.x + x, canvas.y + y);
    await page.mouse.down();
    await page.mouse.move(canvas.x + x, canvas.y + y - 100, { steps: 5 });
    await stepFrames(steps - 1);
    await shot(page, 'viewer-live-drag');
    const dragged = await height();
    await page.mouse.up();
    await page.keyboard.up('Shift');
    // 100 pixels at the body's distance is several centimetres; the
    // critically damped 2 Hz spring covers most of it in 10 frames.
    assert.ok(dragged - free > 0.01, `dragged ${dragged} m against ${free} m without the drag (started at ${start} m)`);
    assert.deepEqual(errors, [], 'the page logged errors');
    await page.close();
  } finally {
    child.kill();
  }
}

const browser = await chromium.launch({ executablePath: BROWSER, args: FLAGS });
try {
  await recording(browser);
  console.log('viewer: recording ok');
  await live(browser);
  console.log('viewer: live ok');
} finally {
  await browser.close();
}
