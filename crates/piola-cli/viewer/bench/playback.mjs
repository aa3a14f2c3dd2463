// How fast `piola view DIR` plays a run (docs/viewer.md, "Measured"):
//
//   node bench/playback.mjs PIOLA_BIN DIR [FRAMES]
//
// Prints JSON: the server's time per request for a frame's positions and
// for its von Mises field (fetched from Node, one at a time, every frame
// up to FRAMES), their sizes, and the page's frames per second showing
// them one after another in headless Chromium (fetch, colour, upload,
// draw; SwiftShader renders on the CPU, so a GPU only draws faster).

import { spawn } from 'node:child_process';
import { chromium } from 'playwright-core';

const [piola, dir, limit] = process.argv.slice(2);
const child = spawn(piola, ['view', dir, '--port', '0'], { stdio: ['ignore', 'pipe', 'inherit'] });
const url = await new Promise((resolve) => {
  let out = '';
  child.stdout.on('data', (d) => {
    out += d;
    const m = out.match(/http:\/\/127\.0\.0\.1:\d+\//);
    if (m) resolve(m[0]);
  });
});
try {
  const status = await (await fetch(`${url}api/status`)).json();
  const frames = Math.min(status.frames, Number(limit || status.frames));
  const timed = async (path) => {
    const t = performance.now();
    const bytes = (await (await fetch(url + path)).arrayBuffer()).byteLength;
    return [performance.now() - t, bytes];
  };
  let [frameMs, fieldMs, frameBytes, fieldBytes] = [0, 0, 0, 0];
  for (let k = 0; k < frames; k++) {
    const [a, b] = await timed(`api/frame/${k}`);
    const [c, d] = await timed(`api/field/${k}/von_mises`);
    [frameMs, fieldMs, frameBytes, fieldBytes] = [frameMs + a, fieldMs + c, b, d];
  }
  const rangeMs = (await timed('api/range/von_mises'))[0];

  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    args: ['--no-sandbox', '--disable-gpu', '--use-angle=swiftshader', '--enable-unsafe-swiftshader',
      '--disable-background-networking', '--disable-component-update', '--no-first-run'],
  });
  const page = await browser.newPage({ viewport: { width: 960, height: 720 } });
  await page.goto(url);
  await page.waitForFunction(() => window.piola && window.piola.ready, null, { timeout: 120000 });
  const pageFps = await page.evaluate(async (n) => {
    const t = performance.now();
    // As the Play button does: show a frame, fetch the next ones meanwhile.
    for (let k = 0; k < n; k++) {
      await window.piola.show(k);
      window.piola.prefetch(k + 1, 8);
    }
    return n / ((performance.now() - t) / 1000);
  }, frames);
  await browser.close();
  console.log(JSON.stringify({
    frames,
    frame_request_ms: frameMs / frames,
    field_request_ms: fieldMs / frames,
    range_request_ms: rangeMs,
    frame_bytes: frameBytes,
    field_bytes: fieldBytes,
    page_frames_per_second: pageFps,
  }, null, 1));
} finally {
  child.kill();
}
