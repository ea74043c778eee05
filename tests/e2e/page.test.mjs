// The real page in a real browser against the real server: it loads, frames arrive, and a mouse
// drag changes the picture. Screenshots go to $EGOEXO_TEST_OUTPUT/e2e (default test-output/).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import path from 'node:path';
import { startServer } from '../lib/server.mjs';
import { launchBrowser, outputDir } from '../lib/browser.mjs';

const outDir = outputDir('e2e');
let server;
let browser;
before(async () => {
  server = await startServer();
  browser = await launchBrowser();
});
after(async () => {
  await browser?.close();
  await server?.stop();
});

// Mean absolute difference between two canvas snapshots, over 16x16-pixel block means (0-255):
// the seabed's fine texture makes per-pixel differences large for any small motion, while block
// means change little when the camera follows the ROV and a lot when it orbits.
function diff(a, b) {
  const block = 16;
  let sum = 0;
  let n = 0;
  for (let by = 0; by + block <= a.height; by += block) {
    for (let bx = 0; bx + block <= a.width; bx += block) {
      for (let k = 0; k < 3; ++k) {
        let sa = 0;
        let sb = 0;
        for (let y = by; y < by + block; ++y) {
          for (let x = bx; x < bx + block; ++x) {
            const i = (y * a.width + x) * 4 + k;
            sa += a.data[i];
            sb += b.data[i];
          }
        }
        sum += Math.abs(sa - sb) / (block * block);
        ++n;
      }
    }
  }
  return sum / n;
}

const snapshot = (page) => page.evaluate(() => {
  const c = document.getElementById('view');
  return { width: c.width, height: c.height,
    data: Array.from(c.getContext('2d').getImageData(0, 0, c.width, c.height).data) };
});

test('the page loads, streams frames, shows fps and latency, and a drag orbits the camera', async () => {
  const page = await browser.newPage({ viewport: { width: 960, height: 600 } });
  const consoleErrors = [];
  page.on('pageerror', (e) => consoleErrors.push(e.message));
  await page.goto(server.url);
  await page.waitForFunction(() => window.egoexo?.stats.framesDrawn >= 5, null, { timeout: 20000 });
  assert.deepEqual(consoleErrors, []);
  assert.equal(await page.locator('#hud-link').textContent(), 'connected');
  // The ground's inlier fraction arrives with the first ground keyframe; what the server does not
  // give (map points: no SLAM in this run) is marked unavailable, not faked.
  await page.waitForFunction(() => /^\d+\.\d %$/.test(document.getElementById('hud-inliers').textContent));
  assert.equal(await page.locator('#hud-mappoints').textContent(), 'n/a');

  // Frames keep arriving: the HUD's frame rate and latency become numbers.
  await page.waitForFunction(() => Number(document.getElementById('hud-fps').textContent) > 0 &&
      !Number.isNaN(Number(document.getElementById('hud-latency').textContent)), null, { timeout: 10000 });
  const size = await page.evaluate(() => [document.getElementById('view').width, document.getElementById('view').height]);
  assert.deepEqual(size, [960, 600]);
  await page.screenshot({ path: path.join(outDir, 'orbit-before-drag.png') });

  // A right-drag pans: the camera stops following the ROV and orbits a fixed point near it,
  // so that from now on the picture changes only where the ROV moves, or when we orbit.
  const seqPan = await page.evaluate(() => window.egoexo.stats.lastSeq);
  await page.mouse.move(300, 300);
  await page.mouse.down({ button: 'right' });
  await page.mouse.move(303, 300);
  await page.mouse.up({ button: 'right' });
  assert.ok(await page.evaluate(() => Array.isArray(window.egoexo.controls.target)), 'pan sets a target');
  await page.waitForFunction((s) => window.egoexo.stats.drawnSeq > s &&
      window.egoexo.stats.drawnSeq === window.egoexo.stats.lastSeq, seqPan, { timeout: 10000 });

  // Drag a third of the width: the camera orbits; wait for a frame answering the new view.
  const b = await snapshot(page);
  const t0 = Date.now();
  const seqBefore = await page.evaluate(() => window.egoexo.stats.lastSeq);
  await page.mouse.move(480, 300);
  await page.mouse.down();
  for (let i = 1; i <= 10; ++i) await page.mouse.move(480 + 32 * i, 300 + 4 * i);
  await page.mouse.up();
  const yaw = await page.evaluate(() => window.egoexo.controls.yaw);
  await page.waitForFunction((s) => window.egoexo.stats.drawnSeq > s &&
      window.egoexo.stats.drawnSeq === window.egoexo.stats.lastSeq, seqBefore, { timeout: 10000 });
  const c = await snapshot(page);
  const elapsed = Date.now() - t0;
  const dragged = diff(b, c);
  await page.screenshot({ path: path.join(outDir, 'orbit-after-drag.png') });
  // The same span of time without input changes the picture only by the ROV's own motion.
  await page.waitForTimeout(elapsed);
  const idle = diff(c, await snapshot(page));
  assert.ok(dragged > 2 * idle && dragged > 8,
    `drag changed the picture by ${dragged.toFixed(2)}/255, the same time idle by ${idle.toFixed(2)}/255 (yaw now ${yaw})`);

  // The wheel zooms: the distance grows and the server answers.
  const distance = await page.evaluate(() => window.egoexo.controls.distance);
  await page.mouse.wheel(0, 400);
  await page.waitForFunction((d) => window.egoexo.controls.distance > d * 1.2, distance);
  assert.deepEqual(consoleErrors, []);
  await page.close();
});

test('keys switch between the orbit view, the ROV camera and the trailing view; metres back by default, auto, frames and seconds', async () => {
  const page = await browser.newPage({ viewport: { width: 800, height: 500 } });
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  await page.goto(server.url);
  await page.waitForFunction(() => window.egoexo?.stats.framesDrawn >= 2, null, { timeout: 20000 });
  const drawnFor = (s) => page.waitForFunction((q) => window.egoexo.stats.drawnSeq >= q, s, { timeout: 15000 });

  await page.keyboard.press('2');
  let seq = await page.evaluate(() => window.egoexo.stats.lastSeq);
  await drawnFor(seq);
  // The camera's frames keep coming: the picture changes as the ROV moves.
  const before = await page.evaluate(() => window.egoexo.stats.framesDrawn);
  await page.waitForFunction((n) => window.egoexo.stats.framesDrawn >= n + 3, before, { timeout: 10000 });
  const size = await page.evaluate(() => [document.getElementById('view').width, document.getElementById('view').height]);
  assert.deepEqual(size, [640, 480], 'the camera frame at its own size');
  assert.equal(await page.locator('#modes button[data-mode="ego"]').getAttribute('aria-pressed'), 'true');
  await page.screenshot({ path: path.join(outDir, 'camera.png') });

  // Trailing view: the slider appears; moving it asks for another past frame.
  await page.keyboard.press('3');
  assert.equal(await page.locator('#eob-control').isVisible(), true);
  seq = await page.evaluate(() => window.egoexo.stats.lastSeq);
  await drawnFor(seq);
  // By distance travelled, by default, never under 0.5 m (inside the vehicle).
  assert.equal(await page.evaluate(() => window.egoexo.state.eobUnit), 'metres');
  assert.match(await page.locator('#mode').textContent(), /^trailing, 1\.5 m back$/);
  assert.equal(await page.locator('#eob-f').getAttribute('min'), '0.5');
  // Auto: the newest frame that shows the whole vehicle; the slider goes.
  await page.locator('#eob-unit').selectOption('auto');
  assert.equal(await page.locator('#eob-f').isVisible(), false);
  seq = await page.evaluate(() => window.egoexo.stats.lastSeq);
  await drawnFor(seq);
  assert.match(await page.locator('#mode').textContent(), /^trailing, auto$/);
  await page.screenshot({ path: path.join(outDir, 'trailing-auto.png') });
  // Frames: 40 by default, at least 10.
  await page.locator('#eob-unit').selectOption('frames');
  assert.equal(await page.locator('#eob-f-value').textContent(), '40');
  assert.equal(await page.locator('#eob-f').getAttribute('min'), '10');
  seq = await page.evaluate(() => window.egoexo.stats.lastSeq);
  await drawnFor(seq);
  const near = await snapshot(page);
  await page.locator('#eob-f').fill('100');
  await page.waitForFunction(() => window.egoexo.state.eobF === 100);
  seq = await page.evaluate(() => window.egoexo.stats.lastSeq);
  await drawnFor(seq);
  assert.equal(await page.locator('#eob-f-value').textContent(), '100');
  const far = await snapshot(page);
  assert.ok(diff(near, far) > 2, `f = 40 and f = 100 look the same (${diff(near, far).toFixed(2)})`);
  await page.screenshot({ path: path.join(outDir, 'trailing.png') });
  // Seconds instead of frames: the view then asks for back_s.
  await page.locator('#eob-unit').selectOption('seconds');
  await page.locator('#eob-f').fill('5');
  await page.waitForFunction(() => window.egoexo.state.eobUnit === 'seconds' && window.egoexo.state.eobF === 5);
  seq = await page.evaluate(() => window.egoexo.stats.lastSeq);
  await drawnFor(seq);
  assert.match(await page.locator('#mode').textContent(), /5 s back/);

  await page.keyboard.press('1');
  await page.waitForFunction(() => document.getElementById('view').width === 800, null, { timeout: 10000 });
  assert.equal(await page.locator('#eob-control').isVisible(), false);
  assert.deepEqual(errors, []);
  await page.close();
});

test('the demo on its own estimates: the HUD shows SLAM\'s map points, the scale from the simulated altimeter and the estimate\'s error', async () => {
  // The server's default demo: our SLAM on the simulated camera, with the simulated telemetry.
  const slamDemo = await startServer(['--demo', '--port', '0']);
  const page = await browser.newPage({ viewport: { width: 960, height: 600 } });
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  try {
    await page.goto(slamDemo.url);
    // While SLAM has no pose yet, the view says so (the first scenes are SLAM's initialisation).
    await page.waitForFunction(() => window.egoexo?.state.scene !== null, null, { timeout: 15000 });
    await page.waitForFunction(() => /^\d+$/.test(document.getElementById('hud-mappoints').textContent), null, { timeout: 30000 });
    await page.waitForFunction(() => /^\d\.\d{3} m\/unit · altimeter$/.test(document.getElementById('hud-scale').textContent), null, { timeout: 40000 });
    assert.equal(await page.locator('#hud-error-row').isHidden(), false);
    assert.match(await page.locator('#hud-error').textContent(), /^\d+\.\d\d m · -?\d+\.\d ° · -?\d+\.\d %$/);
    await page.waitForFunction(() => document.getElementById('hud-tracking').textContent === 'tracking', null, { timeout: 20000 });
    assert.equal(await page.locator('#view-status').isHidden(), true, 'no "no pose" line while SLAM tracks');
    await page.screenshot({ path: path.join(outDir, 'demo-on-slam.png') });
    assert.deepEqual(errors, []);
  } finally {
    await page.close();
    await slamDemo.stop();
  }
});
