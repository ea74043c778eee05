// The page's picture-in-picture, playback controls, touch gestures and layout at large
// viewports, in a real browser against the real server. Screenshots go to
// $EGOEXO_TEST_OUTPUT/e2e (default test-output/). Waits are generous: the test machine has two
// cores shared with the server and the browser; no timing is asserted.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import path from 'node:path';
import { startServer, restartServerOnPort, DEMO_ARGS } from '../lib/server.mjs';
import { frameForLatestView, launchBrowser, outputDir } from '../lib/browser.mjs';

const outDir = outputDir('e2e');
const WAIT = { timeout: 20000 };
const PILOT_TOKEN = 'pilot-test-token';
const TRAINER_TOKEN = 'trainer-test-token';
let server;
let browser;
before(async () => {
  // The server reads its tokens from the environment (tests/lib/server.mjs passes ours on).
  process.env.EGOEXO_PILOT_TOKEN = PILOT_TOKEN;
  process.env.EGOEXO_TRAINER_TOKEN = TRAINER_TOKEN;
  server = await startServer();
  browser = await launchBrowser();
});
after(async () => {
  await browser?.close();
  await server?.stop();
});

// Opens the page (in a new context with `options`) and waits for its first frames.
async function open(query = '', { viewport = { width: 960, height: 600 }, url = server.url, frames = true, ...options } = {}) {
  const context = await browser.newContext({ viewport, ...options });
  const page = await context.newPage();
  page.errors = [];
  page.on('pageerror', (e) => page.errors.push(e.message));
  await page.goto(url + query);
  if (frames) await page.waitForFunction(() => window.egoexo?.stats.framesDrawn >= 2 && window.egoexo.state.scene, null, WAIT);
  page.done = () => context.close();
  return page;
}


// The same for the picture-in-picture's own connection, and the mode it was rendered in.
async function pipFrameForLatestView(page, mode) {
  await page.waitForFunction((m) => {
    const s = window.egoexo.pip.stats;
    return window.egoexo.pip.session && s.lastSeq > 0 && s.drawnSeq >= s.lastSeq &&
      s.drawnWelcome === s.welcomes && s.drawnMode === m;
  }, mode, WAIT);
}

const box = (page, sel) => page.locator(sel).boundingBox();
const overlap = (a, b) => a.x < b.x + b.width && b.x < a.x + a.width && a.y < b.y + b.height && b.y < a.y + a.height;

test('PiP (button or P) opens a second connection: the camera beside orbit and trailing, orbit beside the camera', async () => {
  const page = await open();
  assert.equal(await page.locator('#pip-box').isVisible(), false, 'no inset by default');
  assert.equal(await page.evaluate(() => window.egoexo.pip.ws), null, 'no second connection by default');
  await frameForLatestView(page);

  await page.keyboard.press('p');
  assert.equal(await page.locator('#pip-box').isVisible(), true);
  assert.equal(await page.locator('#pip-toggle').getAttribute('aria-pressed'), 'true');
  await pipFrameForLatestView(page, 'ego');
  // The camera's frames keep coming into the inset, at the camera's size.
  const n = await page.evaluate(() => window.egoexo.pip.stats.framesDrawn);
  await page.waitForFunction((k) => window.egoexo.pip.stats.framesDrawn >= k + 3, n, WAIT);
  assert.deepEqual(await page.evaluate(() => [document.getElementById('pip').width, document.getElementById('pip').height]), [640, 480]);
  // Its own session: the server counts one more client, and the main view is still orbit.
  const sessions = await page.evaluate(() => [window.egoexo.state.session, window.egoexo.pip.session]);
  assert.notEqual(sessions[0], sessions[1], `two sessions: ${sessions}`);
  await page.waitForFunction(() => window.egoexo.state.scene.clients >= 2, null, WAIT);
  await frameForLatestView(page);
  assert.equal(await page.evaluate(() => window.egoexo.stats.drawnMode), 'orbit');
  assert.equal(await page.locator('#pip-label').textContent(), 'camera');

  // Where: about 28% of the width, at the left, above the help line, clear of the HUD.
  const pipBox = await box(page, '#pip-box');
  const help = await box(page, '#help');
  assert.ok(Math.abs(pipBox.width - 0.28 * 960) < 4, `width ${pipBox.width}`);
  assert.ok(pipBox.x < 20 && pipBox.y + pipBox.height <= help.y, `inset ${JSON.stringify(pipBox)}, help ${JSON.stringify(help)}`);
  assert.ok(!overlap(pipBox, await box(page, '#hud')), 'the inset clears the HUD');
  assert.ok(!overlap(pipBox, await box(page, '#modes')), 'the inset clears the mode bar');
  await page.screenshot({ path: path.join(outDir, 'pip-orbit-camera.png') });

  // The main view becomes the camera: the inset shows the orbit view at its own size, and an
  // orbit key changes the inset's camera (a new view on the inset's connection, answered).
  await page.keyboard.press('2');
  await pipFrameForLatestView(page, 'orbit');
  await frameForLatestView(page);
  assert.equal(await page.evaluate(() => window.egoexo.stats.drawnMode), 'ego');
  assert.equal(await page.locator('#pip-label').textContent(), 'orbit');
  const pipCanvas = await page.evaluate(() => {
    const c = document.getElementById('pip');
    return [c.width, c.height, c.clientWidth, c.clientHeight];
  });
  assert.deepEqual(pipCanvas.slice(0, 2), pipCanvas.slice(2), 'the orbit inset is rendered at the inset size');
  const pipSeq = await page.evaluate(() => window.egoexo.pip.stats.lastSeq);
  await page.keyboard.press('ArrowLeft');
  await page.waitForFunction((s) => window.egoexo.pip.stats.lastSeq > s, pipSeq, WAIT);
  await pipFrameForLatestView(page, 'orbit');
  await page.screenshot({ path: path.join(outDir, 'pip-camera-orbit.png') });

  // Trailing: the camera again in the inset.
  await page.keyboard.press('3');
  await pipFrameForLatestView(page, 'ego');
  await frameForLatestView(page);
  assert.equal(await page.evaluate(() => window.egoexo.stats.drawnMode), 'eob');

  // The button closes it: the connection is closed and stays closed, one client fewer.
  await page.evaluate(() => { window.pipSocket = window.egoexo.pip.ws; });
  const welcomes = await page.evaluate(() => window.egoexo.pip.stats.welcomes);
  await page.locator('#pip-toggle').click();
  assert.equal(await page.locator('#pip-box').isVisible(), false);
  assert.equal(await page.locator('#pip-toggle').getAttribute('aria-pressed'), 'false');
  await page.waitForFunction(() => window.pipSocket.readyState === WebSocket.CLOSED, null, WAIT);
  await page.waitForFunction(() => window.egoexo.state.scene.clients === 1, null, WAIT);
  await page.waitForTimeout(1500);  // longer than the first reconnect delay
  assert.equal(await page.evaluate(() => window.egoexo.pip.ws), null, 'no reconnect after closing');
  assert.equal(await page.evaluate(() => window.egoexo.pip.stats.welcomes), welcomes);

  // And the button opens it again.
  await page.locator('#pip-toggle').click();
  await pipFrameForLatestView(page, 'ego');
  assert.deepEqual(page.errors, []);
  await page.done();
});

test('PiP reconnects after the server restarts, like the main view', async () => {
  let own = await startServer();
  const port = own.port;
  const page = await open('?mode=ego', { viewport: { width: 800, height: 500 }, url: own.url });
  await page.keyboard.press('p');
  await pipFrameForLatestView(page, 'orbit');
  const welcomes = await page.evaluate(() => [window.egoexo.stats.welcomes, window.egoexo.pip.stats.welcomes]);
  assert.deepEqual(welcomes, [1, 1]);

  await own.stop();
  await page.waitForFunction(() => window.egoexo.pip.stats.disconnects >= 1 && !window.egoexo.pip.session, null, WAIT);
  own = await restartServerOnPort(port);
  try {
    // Backoff is at most 8 s; give it two rounds. Both connections get new sessions and frames.
    await page.waitForFunction((w) => window.egoexo.pip.stats.welcomes > w[1] &&
        window.egoexo.stats.welcomes > w[0], welcomes, { timeout: 30000 });
    await pipFrameForLatestView(page, 'orbit');
    await frameForLatestView(page);
    assert.equal(await page.locator('#pip-box').isVisible(), true);
    assert.equal(await page.evaluate(() => window.egoexo.stats.drawnMode), 'ego');
    assert.deepEqual(page.errors, []);
  } finally {
    await page.done();
    await own.stop();
  }
});

test('playback controls are hidden on a live dive, where every button could only be refused, for every role', async () => {
  // (A replay shows them to pilot and trainer: page_replay.test.mjs.)
  for (const [role, token] of [['pilot', PILOT_TOKEN], ['trainer', TRAINER_TOKEN], ['observer', '']]) {
    const page = await open(`?role=${role}&token=${token}`);
    await page.waitForFunction((r) => document.getElementById('hud-role').textContent === r, role, WAIT);
    await page.waitForFunction(() => window.egoexo.state.scene?.dive_s > 0, null, WAIT);
    assert.equal(await page.locator('#playback').isVisible(), false, `${role}: no controls on a live dive`);
    assert.equal(await page.locator('#inst-playback').isVisible(), false, `${role}: no replay state`);
    assert.deepEqual(page.errors, []);
    await page.done();
  }
});

// Sends a CDP touch event with the given points ([x, y] CSS px).
const touch = (cdp, type, points) => cdp.send('Input.dispatchTouchEvent', {
  type, touchPoints: points.map(([x, y], id) => ({ x, y, id, radiusX: 1, radiusY: 1, force: 1 })),
});

test('touch: a one-finger drag orbits and the server answers; a two-finger pinch zooms', async () => {
  const page = await open('', { viewport: { width: 1024, height: 768 }, hasTouch: true, isMobile: true });
  const cdp = await page.context().newCDPSession(page);
  await frameForLatestView(page);
  const yaw = await page.evaluate(() => window.egoexo.controls.yaw);
  const seq = await page.evaluate(() => window.egoexo.stats.lastSeq);
  await touch(cdp, 'touchStart', [[500, 380]]);
  for (let i = 1; i <= 10; ++i) await touch(cdp, 'touchMove', [[500 + 20 * i, 380]]);
  await touch(cdp, 'touchEnd', []);
  const after = await page.evaluate(() => window.egoexo.controls.yaw);
  const turned = Math.abs((((after - yaw) % 360) + 540) % 360 - 180);
  assert.ok(turned > 20, `yaw ${yaw} -> ${after}`);
  await page.waitForFunction((s) => window.egoexo.stats.lastSeq > s && window.egoexo.stats.drawnSeq >= window.egoexo.stats.lastSeq,
    seq, WAIT);

  // Pinch out (the fingers 100 px apart, then 300): closer, by about the ratio of the spreads.
  const distance = await page.evaluate(() => window.egoexo.controls.distance);
  await touch(cdp, 'touchStart', [[462, 380], [562, 380]]);
  for (let i = 1; i <= 10; ++i) await touch(cdp, 'touchMove', [[462 - 10 * i, 380], [562 + 10 * i, 380]]);
  await touch(cdp, 'touchEnd', []);
  const closer = await page.evaluate(() => window.egoexo.controls.distance);
  assert.ok(closer < distance * 0.6, `pinch out: distance ${distance} -> ${closer}`);
  await frameForLatestView(page);
  // Pinch in: farther again.
  await touch(cdp, 'touchStart', [[362, 380], [662, 380]]);
  for (let i = 1; i <= 10; ++i) await touch(cdp, 'touchMove', [[362 + 10 * i, 380], [662 - 10 * i, 380]]);
  await touch(cdp, 'touchEnd', []);
  const farther = await page.evaluate(() => window.egoexo.controls.distance);
  assert.ok(farther > closer * 1.6, `pinch in: distance ${closer} -> ${farther}`);
  await frameForLatestView(page);
  await page.screenshot({ path: path.join(outDir, 'touch-1024.png') });
  assert.deepEqual(page.errors, []);
  await page.done();
});

test('at 1280x720 and 1920x1080 the frame follows the viewport (capped at 1920x1080) and no panel overlaps the top-right bar', async () => {
  const cases = [
    [{ width: 1280, height: 720 }, 1, [1280, 720]],
    [{ width: 1920, height: 1080 }, 1, [1920, 1080]],
    [{ width: 1280, height: 720 }, 2, [1920, 1080]],  // 2560x1440 device pixels: the server's limit
  ];
  for (const [viewport, deviceScaleFactor, expected] of cases) {
    const what = `${viewport.width}x${viewport.height}@${deviceScaleFactor}`;
    // As a pilot, with the inset open (a live dive: no playback controls).
    const page = await open(`?role=pilot&token=${PILOT_TOKEN}`, { viewport, deviceScaleFactor });
    await frameForLatestView(page);
    await page.waitForFunction((e) => document.getElementById('view').width === e[0] &&
        document.getElementById('view').height === e[1], expected, WAIT);
    assert.match(await page.locator('#hud-size').textContent(), new RegExp(`^${expected[0]}×${expected[1]},`), what);
    assert.deepEqual(await page.evaluate(() => window.egoexo.state.limits.max_width), 1920);
    await page.keyboard.press('p');
    await pipFrameForLatestView(page, 'ego');

    for (const mode of ['1', '3']) {  // the trailing view's slider widens the mode bar
      await page.keyboard.press(mode);
      const bar = await box(page, '#modes');
      assert.ok(bar.x >= 0 && bar.x + bar.width <= viewport.width && bar.y >= 0, `${what}: mode bar ${JSON.stringify(bar)}`);
      const panels = ['#hud', '#presets', '#playback', '#help', '#plot-box', '#minimap-box', '#pip-box', '#instruments'];
      for (const sel of panels) {
        if (!(await page.locator(sel).isVisible())) continue;
        const b = await box(page, sel);
        assert.ok(!overlap(bar, b), `${what} mode ${mode}: ${sel} ${JSON.stringify(b)} overlaps the mode bar ${JSON.stringify(bar)}`);
        assert.ok(b.x >= 0 && b.y >= 0 && b.x + b.width <= viewport.width && b.y + b.height <= viewport.height,
          `${what}: ${sel} ${JSON.stringify(b)} inside the viewport`);
      }
      // The panels of the column do not overlap each other either.
      const column = ['#presets', '#playback'];
      for (const sel of column) {
        if (!(await page.locator(sel).isVisible())) continue;
        for (const other of panels.filter((p) => p !== sel)) {
          if (!(await page.locator(other).isVisible())) continue;
          assert.ok(!overlap(await box(page, sel), await box(page, other)), `${what}: ${sel} overlaps ${other}`);
        }
      }
    }
    await page.keyboard.press('1');
    await frameForLatestView(page);
    await page.screenshot({ path: path.join(outDir, `size-${what}.png`) });
    assert.deepEqual(page.errors, []);
    await page.done();
  }
});

test('when the observers\' cameras are all taken the page says so and shows the pilot\'s view, then its own once one frees', async () => {
  const srv = await startServer([...DEMO_ARGS, '--port', '0', '--observer-cameras', '1']);
  const pages = [];
  try {
    const first = await open('?yaw=100', { url: srv.url });  // holds the one observer camera
    pages.push(first);
    const pilot = await open(`?role=pilot&token=${PILOT_TOKEN}&yaw=250`, { url: srv.url });
    pages.push(pilot);
    const late = await open('?yaw=200', { url: srv.url });
    pages.push(late);
    // Refused: a notice (not a toast), and the pilot's frames for the stand-in view.
    await late.waitForFunction(() => window.egoexo.state.cameraBusy?.fallback === 'follow' &&
      window.egoexo.stats.drawnSeq === window.egoexo.state.cameraBusy.seq, null, WAIT);
    assert.match(await late.locator('#camera-busy').innerText(), /All 1 observer cameras .* in use: showing the pilot's view/);
    assert.equal(await late.locator('#toast').isVisible(), false);
    assert.deepEqual((await late.evaluate(() => window.egoexo.stats.errors)).map((e) => e.code), ['busy']);
    await late.screenshot({ path: path.join(outDir, 'cameras_busy.png') });
    // No pilot to follow: the ROV's camera instead, at the next retry.
    await pilot.done();
    await late.waitForFunction(() => window.egoexo.state.cameraBusy?.fallback === 'ego', null, WAIT);
    assert.match(await late.locator('#camera-busy').innerText(), /showing the ROV's camera/);
    // The camera frees: at the next retry the page gets its own view, and the notice goes.
    await first.done();
    await late.waitForFunction(() => window.egoexo.state.cameraBusy === null, null, WAIT);
    await frameForLatestView(late);
    assert.equal(await late.locator('#camera-busy').isVisible(), false);
    assert.equal(await late.evaluate(() => window.egoexo.controls.yaw), 200);
    assert.deepEqual(late.errors, []);
  } finally {
    for (const p of pages) await p.done().catch(() => {});
    await srv.stop();
  }
});

test('?mode=follow and the "Pilot\'s view" button show exactly the pilot\'s frames; a pilot has no such button', async () => {
  const pages = [];
  try {
    const follower = await open('?mode=follow', { frames: false });  // before any pilot: says so, then waits
    pages.push(follower);
    await follower.waitForFunction(() => window.egoexo.stats.errors.some((e) => e.code === 'not_found'), null, WAIT);
    const pilot = await open(`?role=pilot&token=${PILOT_TOKEN}&mode=ego`);
    pages.push(pilot);
    assert.equal(await pilot.locator('#modes button[data-mode="follow"]').isVisible(), false);
    // The follower asks again and gets the pilot's own camera frames (mode ego), not an orbit.
    await follower.waitForFunction(() => window.egoexo.stats.framesDrawn >= 3 && window.egoexo.stats.drawnMode === 'ego', null, WAIT);
    assert.equal(await follower.locator('#mode').textContent(), "pilot's view");
    assert.equal(await follower.locator('#modes button[data-mode="follow"]').getAttribute('aria-pressed'), 'true');
    // The pilot switches to orbit: the follower's picture follows.
    await pilot.keyboard.press('1');
    await follower.waitForFunction(() => window.egoexo.stats.drawnMode === 'orbit', null, WAIT);
    // The button (key 4) from another mode.
    const other = await open('?mode=ego');
    pages.push(other);
    await other.locator('#modes button[data-mode="follow"]').click();
    await other.waitForFunction(() => window.egoexo.state.mode === 'follow' && window.egoexo.stats.drawnMode === 'orbit', null, WAIT);
    for (const p of pages) assert.deepEqual(p.errors, []);
  } finally {
    for (const p of pages) await p.done();
  }
});

test('a trainer sees who is connected and what each views; an observer has no such list', async () => {
  const pages = [];
  try {
    const trainer = await open(`?role=trainer&token=${TRAINER_TOKEN}&name=teacher`);
    pages.push(trainer);
    const student = await open('?name=student-7&mode=ego');
    pages.push(student);
    assert.equal(await student.locator('#clients-toggle').isVisible(), false);
    await trainer.locator('#clients-toggle').click();
    await trainer.waitForFunction(() => [...document.querySelectorAll('#clients-list tr')]
      .some((tr) => tr.textContent === 'student-7observercamera'), null, WAIT);
    const rows = await trainer.evaluate(() => [...document.querySelectorAll('#clients-list tr')].map((tr) =>
      [...tr.children].map((td) => td.textContent)));
    assert.ok(rows.some((r) => r[0] === 'teacher (you)' && r[1] === 'trainer' && r[2] === 'orbit'), JSON.stringify(rows));
    await trainer.screenshot({ path: path.join(outDir, 'clients-list.png') });
    assert.equal(await student.evaluate(() => window.egoexo.state.clients), undefined);
    for (const p of pages) assert.deepEqual(p.errors, []);
  } finally {
    for (const p of pages) await p.done();
  }
});

test('a trainer brings 5 observers to its view, locks them to it (they show its frames) and releases them', async () => {
  const pages = [];
  try {
    const trainer = await open(`?role=trainer&token=${TRAINER_TOKEN}&name=teacher&yaw=222&pitch=40&distance=6`);
    pages.push(trainer);
    const students = [];
    for (let i = 0; i < 5; ++i) students.push(await open(`?name=student-${i}&yaw=${10 * i}`, { viewport: { width: 480, height: 320 } }));
    pages.push(...students);
    assert.equal(await students[0].locator('#push-view').isVisible(), false);
    await trainer.locator('#push-view').click();
    for (const s of students) {
      await s.waitForFunction(() => window.egoexo.stats.pushed >= 1, null, WAIT);
      const c = await s.evaluate(() => ({ yaw: window.egoexo.controls.yaw, pitch: window.egoexo.controls.pitch, distance: window.egoexo.controls.distance, mode: window.egoexo.state.mode }));
      assert.deepEqual(c, { yaw: 222, pitch: 40, distance: 6, mode: 'orbit' });
      await frameForLatestView(s);
    }
    // Locked: they follow the trainer; their own mode keys are refused with a toast.
    await trainer.locator('#lock-class').click();
    for (const s of students) {
      await s.waitForFunction(() => window.egoexo.state.locked && window.egoexo.state.mode === 'follow', null, WAIT);
      await frameForLatestView(s);
    }
    assert.match(await students[0].locator('#mode').textContent(), /^teacher's view \(locked\)$/);
    await students[0].keyboard.press('2');
    assert.equal(await students[0].evaluate(() => window.egoexo.state.mode), 'follow');
    assert.match(await students[0].locator('#toast').textContent(), /locked to teacher's view/);
    await students[0].screenshot({ path: path.join(outDir, 'class-locked.png') });
    // Released: their own view again.
    await trainer.locator('#lock-class').click();
    for (const s of students) await s.waitForFunction(() => !window.egoexo.state.locked && window.egoexo.state.mode === 'orbit', null, WAIT);
    await students[1].keyboard.press('2');
    assert.equal(await students[1].evaluate(() => window.egoexo.state.mode), 'ego');
    for (const p of pages) assert.deepEqual(p.errors, []);
  } finally {
    for (const p of pages) await p.done();
  }
});
