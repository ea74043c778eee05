// The page's pilot features in a real browser against the real server (issue 8): keys and the
// help overlay, orbit presets, HUD fields, the minimap and the altitude plot, compact mode and
// URL parameters, Cockpit embedding, and reconnecting. Screenshots go to
// $EGOEXO_TEST_OUTPUT/e2e (default test-output/). Waits are generous: the test machine has two
// cores shared with the server and the browser; no timing is asserted.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import { startServer, restartServerOnPort, SIM_BIN } from '../lib/server.mjs';
import { frameForLatestView, launchBrowser, outputDir } from '../lib/browser.mjs';

const outDir = outputDir('e2e');
const WAIT = { timeout: 20000 };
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

// Opens the page (with a URL query) and waits for its first frames; collects page errors.
async function open(query = '', viewport = { width: 960, height: 600 }, url = server.url) {
  const page = await browser.newPage({ viewport });
  page.errors = [];
  page.on('pageerror', (e) => page.errors.push(e.message));
  await page.goto(url + query);
  await page.waitForFunction(() => window.egoexo?.stats.framesDrawn >= 2 && window.egoexo.state.scene, null, WAIT);
  return page;
}


// Presses a key that changes the view, then waits for the view it sends and a frame answering it
// (views go out on the next animation frame, not at the key press).
async function pressAndFrame(page, key) {
  const seqBefore = await page.evaluate(() => window.egoexo.stats.lastSeq);
  await page.keyboard.press(key);
  await page.waitForFunction((s) => window.egoexo.stats.lastSeq > s, seqBefore, WAIT);
  return frameForLatestView(page);
}

const camera = (page) => page.evaluate(() => {
  const c = window.egoexo.controls;
  return { yaw: c.yaw, pitch: c.pitch, distance: c.distance, target: c.target };
});
const angleDiff = (a, b) => Math.abs((((a - b) % 360) + 540) % 360 - 180);

test('keys orbit, zoom, reset and toggle follow; each change gets a frame; ? opens the help', async () => {
  const page = await open('?yaw=100&pitch=30&distance=5');
  assert.deepEqual(await camera(page), { yaw: 100, pitch: 30, distance: 5, target: null }, 'URL view');
  await frameForLatestView(page);

  const steps = [
    ['ArrowLeft', (c) => c.yaw === 105],
    ['ArrowRight', (c) => c.yaw === 100],
    ['ArrowUp', (c) => c.pitch === 35],
    ['ArrowDown', (c) => c.pitch === 30],
    ['+', (c) => Math.abs(c.distance - 5 / 1.2) < 1e-9],
    ['-', (c) => Math.abs(c.distance - 5) < 1e-9],
  ];
  for (const [key, ok] of steps) {
    const seqBefore = await page.evaluate(() => window.egoexo.stats.lastSeq);
    await page.keyboard.press(key);
    const c = await camera(page);
    assert.ok(ok(c), `after ${key}: ${JSON.stringify(c)}`);
    // The page sent a new view and the server answered it.
    await page.waitForFunction((s) => window.egoexo.stats.lastSeq > s, seqBefore, WAIT);
    await frameForLatestView(page);
  }

  // F: the target freezes at the ROV's position of that moment; F again: follow.
  let seqBefore = await page.evaluate(() => window.egoexo.stats.lastSeq);
  await page.keyboard.press('f');
  const fixed = await page.evaluate(() => ({ t: window.egoexo.controls.target, rov: window.egoexo.state.scene.rov_pose.position }));
  assert.ok(Array.isArray(fixed.t) && fixed.t.length === 3, `target ${JSON.stringify(fixed.t)}`);
  assert.ok(Math.hypot(fixed.t[0] - fixed.rov[0], fixed.t[1] - fixed.rov[1], fixed.t[2] - fixed.rov[2]) < 1,
    `target ${fixed.t} is the ROV's position ${fixed.rov}`);
  assert.equal(await page.locator('#hud-follow').textContent(), 'off');
  await page.waitForFunction((q) => window.egoexo.stats.lastSeq > q, seqBefore, WAIT);
  await frameForLatestView(page);
  await page.keyboard.press('F');
  assert.equal((await camera(page)).target, null);
  assert.equal(await page.locator('#hud-follow').textContent(), 'on');

  // M: map points on, a new view answered, off again.
  seqBefore = await page.evaluate(() => window.egoexo.stats.lastSeq);
  await page.keyboard.press('m');
  assert.equal(await page.locator('#hud-points').textContent(), 'on');
  assert.equal(await page.evaluate(() => window.egoexo.state.points), true);
  await page.waitForFunction((q) => window.egoexo.stats.lastSeq > q, seqBefore, WAIT);
  await frameForLatestView(page);
  await page.keyboard.press('M');
  assert.equal(await page.locator('#hud-points').textContent(), 'off');

  // R: behind the ROV, pitch 25, 3 m, following.
  await page.keyboard.press('ArrowUp');
  await page.keyboard.press('f');
  await frameForLatestView(page);
  seqBefore = await page.evaluate(() => window.egoexo.stats.lastSeq);
  await page.keyboard.press('r');
  const reset = await camera(page);
  const heading = await page.evaluate(() => window.egoexo.state.scene.rov_pose.heading_deg);
  // The ROV may turn a little between the key press and the read: 5 degrees of slack.
  assert.ok(angleDiff(reset.yaw, heading + 180) < 5, `yaw ${reset.yaw}, heading ${heading}`);
  assert.deepEqual([reset.pitch, reset.distance, reset.target], [25, 3, null]);
  await page.waitForFunction((q) => window.egoexo.stats.lastSeq > q, seqBefore, WAIT);
  await frameForLatestView(page);

  // ?: the help overlay lists the keys and gestures; ? again or Escape closes it.
  assert.equal(await page.locator('#help-overlay').isVisible(), false);
  await page.keyboard.press('?');
  assert.equal(await page.locator('#help-overlay').isVisible(), true);
  const help = await page.locator('#help-overlay').textContent();
  for (const words of ['orbit view', 'zoom in', 'reset the orbit camera', 'follow the ROV', 'double-click', 'minimap']) {
    assert.ok(help.includes(words), `help lacks "${words}": ${help}`);
  }
  await page.screenshot({ path: path.join(outDir, 'help-overlay.png') });
  await page.keyboard.press('Escape');
  assert.equal(await page.locator('#help-overlay').isVisible(), false);

  // Keys typed into a text input are the input's: neither the mode nor the camera changes.
  await page.evaluate(() => {
    const input = Object.assign(document.createElement('input'), { id: 'typing', type: 'text' });
    input.style.cssText = 'position:fixed;left:300px;top:300px;z-index:9';
    document.body.append(input);
  });
  const beforeTyping = await camera(page);
  await page.locator('#typing').focus();
  await page.keyboard.type('2r?f+');
  await page.keyboard.press('ArrowLeft');
  assert.equal(await page.locator('#typing').inputValue(), '2r?f+');
  assert.equal(await page.evaluate(() => window.egoexo.state.mode), 'orbit');
  assert.deepEqual(await camera(page), beforeTyping);
  assert.equal(await page.locator('#help-overlay').isVisible(), false);
  assert.deepEqual(page.errors, []);
  await page.close();
});

test('orbit cues: the drop line hangs from the ROV in the picture with its altitude; G toggles the grid and rings', async () => {
  const page = await open('?grid=1');
  await page.waitForFunction(() => window.egoexo.stats.cues?.segments > 40, null, WAIT);
  const cues = await page.evaluate(() => window.egoexo.stats.cues);
  const size = await page.evaluate(() => [document.getElementById('cues').width, document.getElementById('cues').height]);
  // The orbit camera looks at the ROV (follow on): the line's top is the picture's centre, as
  // the server drew it; the ground is below it on screen (the camera is above the vehicle).
  const [[top, bottom]] = cues.drop;
  assert.ok(Math.abs(top[0] - size[0] / 2) < 3 && Math.abs(top[1] - size[1] / 2) < 3, `top ${top} in ${size}`);
  assert.ok(bottom[1] > top[1] + 5, `bottom ${bottom} below top ${top}`);
  const altitude = await page.evaluate(() => window.egoexo.state.scene.altitude_m);
  assert.ok(cues.labels.includes(`${altitude.toFixed(2)} m`) || cues.labels.some((t) => /^\d+\.\d\d m$/.test(t)), cues.labels.join(' | '));
  assert.ok(cues.labels.includes(`${cues.spacing} m`), 'the first ring is labelled with the spacing');
  assert.match(await page.locator('#cues-legend').textContent(), new RegExp(`^grid ${cues.spacing} m · rings .* · dark gaps in the ground: no data$`));
  // Drawn, not only computed: the line's middle is painted on the overlay.
  const painted = await page.evaluate(([a, b]) => {
    const ctx = document.getElementById('cues').getContext('2d');
    const x = Math.round((a[0] + b[0]) / 2), y = Math.round((a[1] + b[1]) / 2);
    let alpha = 0;
    for (let dy = -4; dy <= 4; ++dy) alpha = Math.max(alpha, ...ctx.getImageData(x - 2, y + dy, 5, 1).data.filter((_, i) => i % 4 === 3));
    return alpha;
  }, [top, bottom]);
  assert.ok(painted > 100, `alpha ${painted} on the drop line`);
  await page.screenshot({ path: path.join(outDir, 'orbit-cues.png') });
  // G: the grid and rings off at once (no new frame needed), the drop line stays.
  await page.keyboard.press('g');
  await page.waitForFunction(() => window.egoexo.stats.cues.segments === 1, null, WAIT);
  assert.equal(await page.locator('#presets button[data-action="grid"]').getAttribute('aria-pressed'), 'false');
  assert.equal(await page.locator('#cues-legend').textContent(), 'dark gaps in the ground: no data');
  await page.locator('#presets button[data-action="grid"]').click();
  await page.waitForFunction(() => window.egoexo.stats.cues.segments > 40, null, WAIT);
  // The camera's own view has none.
  await page.keyboard.press('2');
  await page.waitForFunction(() => window.egoexo.stats.drawnMode === 'ego' && document.getElementById('cues-legend').hidden, null, WAIT);
  assert.equal(await page.evaluate(() => window.egoexo.stats.cues), null);
  assert.deepEqual(page.errors, []);
  await page.close();
});

test('orbit presets set the yaw relative to the ROV heading and show only in orbit mode', async () => {
  const page = await open();
  assert.equal(await page.locator('#presets').isVisible(), true);
  await page.waitForFunction(() => !document.querySelector('#presets button').disabled, null, WAIT);
  const expected = { back: [180, 25], front: [0, 25], side: [90, 25], top: [180, 89] };
  for (const [name, [dyaw, pitch]] of Object.entries(expected)) {
    const seqBefore = await page.evaluate(() => window.egoexo.stats.lastSeq);
    await page.locator(`#presets button[data-preset="${name}"]`).click();
    const { c, heading } = await page.evaluate(() => ({
      c: { yaw: window.egoexo.controls.yaw, pitch: window.egoexo.controls.pitch },
      heading: window.egoexo.state.scene.rov_pose.heading_deg,
    }));
    // The heading may have moved by a scene between the click and the read: allow 5 degrees.
    assert.ok(angleDiff(c.yaw, heading + dyaw) < 5, `${name}: yaw ${c.yaw}, heading ${heading}`);
    assert.equal(c.pitch, pitch, name);
    await page.waitForFunction((s) => window.egoexo.stats.lastSeq > s, seqBefore, WAIT);
    await frameForLatestView(page);
    await page.screenshot({ path: path.join(outDir, `preset-${name}.png`) });
  }
  await page.keyboard.press('2');
  assert.equal(await page.locator('#presets').isVisible(), false, 'presets hidden in the camera view');
  await page.keyboard.press('1');
  assert.equal(await page.locator('#presets').isVisible(), true);
  assert.deepEqual(page.errors, []);
  await page.close();
});

test('the HUD shows role, clients, tracking and altitude, with "–" for fields the server does not send', async () => {
  const page = await open('?role=observer');
  await page.waitForFunction(() => document.getElementById('hud-role').textContent !== '–', null, WAIT);
  assert.equal(await page.locator('#hud-role').textContent(), 'observer');
  await page.waitForFunction(() => /^\d+$/.test(document.getElementById('hud-clients').textContent), null, WAIT);
  assert.ok(Number(await page.locator('#hud-clients').textContent()) >= 1);

  const scene = await page.evaluate(() => window.egoexo.state.scene);
  const tracking = await page.locator('#hud-tracking').textContent();
  const altitude = await page.locator('#hud-altitude').textContent();
  if (typeof scene.tracking_state === 'string') {
    assert.ok(tracking.startsWith(scene.tracking_state), `tracking "${tracking}" for "${scene.tracking_state}"`);
  } else {
    assert.equal(tracking, '–', 'no tracking_state from the server yet');
  }
  if (typeof scene.altitude_m === 'number') {
    assert.match(altitude, /^-?\d+\.\d\d m$/);
    await page.waitForFunction(() => document.getElementById('plot-note').hidden, null, WAIT);
  } else {
    assert.equal(altitude, '–', 'no altitude_m from the server yet');
    assert.equal(await page.locator('#plot-note').isVisible(), true);
  }

  // The formatting and the "lost for N s" clock themselves, in the page's own modules.
  const formatted = await page.evaluate(async () => {
    const hud = await import('/hud.js');
    const clock = new hud.TrackingClock();
    const out = [hud.num(1.234, 2, 'm'), hud.num(undefined, 2, 'm'), hud.num(NaN, 2), hud.lakeValue(12.3),
      hud.lakeValue(null), clock.text(0)];
    clock.update('tracking', 0);
    out.push(clock.text(0));
    clock.update('lost', 1000);
    clock.update('lost', 5000);  // still the first loss
    out.push(clock.text(13500));
    clock.update('tracking', 14000);
    out.push(clock.text(15000));
    return out;
  });
  assert.deepEqual(formatted, ['1.23 m', '–', '–', '12.3', '–', '–', 'tracking', 'lost for 12 s', 'tracking']);

  // The altitude plot draws samples (fed to the page's own StripPlot: 2 minutes of a dive).
  const plotted = await page.evaluate(async () => {
    const { StripPlot } = await import('/plot.js');
    const c = Object.assign(document.createElement('canvas'), { id: 'plot-test' });
    c.style.cssText = 'position:fixed;left:0;top:0;width:200px;height:72px';
    document.body.append(c);
    const p = new StripPlot(c, { windowS: 120, label: 'altitude', unit: 'm' });
    for (let t = 0; t <= 200; t += 0.1) p.add(t, 1.5 + Math.sin(t / 10));
    p.draw();
    const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
    let line = 0;
    for (let i = 0; i < d.length; i += 4) if (d[i + 2] > 150 && d[i] < 140) ++line;  // #5fc8e8-ish
    c.remove();
    return { kept: p.samples[0][0], line };
  });
  assert.ok(plotted.kept >= 80 - 1e-6, `the plot keeps only the last 120 s (oldest ${plotted.kept})`);
  assert.ok(plotted.line > 100, `the plot drew ${plotted.line} line pixels`);
  assert.deepEqual(page.errors, []);
  await page.close();
});

// Pixels of a canvas that differ from its background (the panel colour over the page).
const nonBackground = (page, id) => page.evaluate((cid) => {
  const c = document.getElementById(cid);
  const d = c.getContext('2d').getImageData(0, 0, c.width, c.height).data;
  const [r, g, b] = [d[0], d[1], d[2]];  // the top-left corner is background
  let n = 0;
  for (let i = 0; i < d.length; i += 4) {
    if (Math.abs(d[i] - r) + Math.abs(d[i + 1] - g) + Math.abs(d[i + 2] - b) > 60) ++n;
  }
  return n;
}, id);

test('the minimap draws the trajectory and the ROV, and a click sets the orbit target', async () => {
  const page = await open();
  // Not every scene carries `trajectory` (later ones only append): wait for points to arrive,
  // and take a server that sends none in 10 s for one without trajectories.
  const hasTrajectory = await page.waitForFunction(() => window.egoexo.minimap.points.length > 1, null,
    { timeout: 10000 }).then(() => true, () => false);
  if (hasTrajectory) {
    assert.equal(await page.locator('#minimap-note').isVisible(), false);
    assert.ok(await nonBackground(page, 'minimap') > 50, 'trajectory pixels on the minimap');
  } else {
    // The server does not send `trajectory` yet: the minimap says so, and shows the ROV alone.
    assert.equal(await page.locator('#minimap-note').isVisible(), true);
    assert.equal(await page.locator('#minimap-note').textContent(), 'no trajectory from the server');
    assert.ok(await nonBackground(page, 'minimap') > 10, 'the ROV triangle on the minimap');
  }

  // The trajectory protocol itself, in the page's own Minimap: start 0 sets, later starts
  // replace from there on, a gap is an error that leaves the points alone.
  const merged = await page.evaluate(async () => {
    const { Minimap } = await import('/minimap.js');
    const c = Object.assign(document.createElement('canvas'), { id: 'minimap-test' });
    c.style.cssText = 'position:fixed;left:0;top:0;width:200px;height:200px';
    document.body.append(c);
    const m = new Minimap(c, () => {});
    m.apply({ start: 0, points: [[0, 0, -5], [10, 0, -5], [10, 10, -5]] });
    m.apply({ start: 2, points: [[10, 5, -5], [0, 5, -5]] });
    let gap = null;
    try { m.apply({ start: 9, points: [[1, 1, 1]] }); } catch (e) { gap = e.message; }
    m.draw([0, 5, -5], 180, null);
    const pick = m.toWorld(100, 100);  // the centre: the middle of the bounds
    return { points: m.points, gap, pick };
  });
  assert.deepEqual(merged.points, [[0, 0, -5], [10, 0, -5], [10, 5, -5], [0, 5, -5]]);
  assert.match(merged.gap, /starts at 9 but only 4 points/);
  assert.ok(Math.abs(merged.pick[0] - 5) < 1e-9 && Math.abs(merged.pick[1] - 2.5) < 1e-9, `pick ${merged.pick}`);
  assert.ok(await nonBackground(page, 'minimap-test') > 300, 'trajectory pixels on the test minimap');
  await page.screenshot({ path: path.join(outDir, 'minimap-trajectory.png') });
  await page.evaluate(() => document.getElementById('minimap-test').remove());

  // A click on the page's minimap: the target becomes that world point at the ROV's z,
  // following stops, and the server answers the new view.
  const seqBefore = await page.evaluate(() => window.egoexo.stats.lastSeq);
  const box = await page.locator('#minimap').boundingBox();
  await page.mouse.click(box.x + box.width * 0.25, box.y + box.height * 0.25);
  const { target, rov, expected } = await page.evaluate((p) => ({
    target: window.egoexo.controls.target,
    rov: window.egoexo.state.scene.rov_pose.position,
    expected: window.egoexo.minimap.toWorld(p[0], p[1]),
  }), [box.width * 0.25, box.height * 0.25]);
  assert.ok(Array.isArray(target), 'the click set a target');
  // Up-left of the centre: west and north of the middle of the map; the map may have re-fitted
  // by a scene since the click, so compare loosely.
  assert.ok(Math.hypot(target[0] - expected[0], target[1] - expected[1]) < 2, `target ${target}, map says ${expected}`);
  assert.ok(Math.abs(target[2] - rov[2]) < 0.5, `target z ${target[2]}, ROV z ${rov[2]}`);
  assert.equal(await page.locator('#hud-follow').textContent(), 'off');
  await page.waitForFunction((s) => window.egoexo.stats.lastSeq > s, seqBefore, WAIT);
  await frameForLatestView(page);
  await page.screenshot({ path: path.join(outDir, 'minimap-click.png') });
  assert.deepEqual(page.errors, []);
  await page.close();
});

test('compact mode (?compact=1 or a narrow viewport) keeps the picture and hides help, plot and minimap', async () => {
  for (const [query, viewport] of [['?compact=1', { width: 800, height: 450 }], ['', { width: 480, height: 360 }]]) {
    const page = await open(query, viewport);
    assert.equal(await page.evaluate(() => window.egoexo.state.compact), true, `${query} ${viewport.width}`);
    for (const id of ['#minimap-box', '#plot-box', '#help', '#hud-fps']) {
      assert.equal(await page.locator(id).isVisible(), false, `${id} hidden (${query} ${viewport.width} px)`);
    }
    // The HUD in 3 rows (link, picture age, tracking): the instruments line has the altitude.
    assert.equal(await page.locator('#hud-altitude').isVisible(), false);
    for (const id of ['#view', '#hud', '#hud-link', '#hud-age', '#hud-tracking', '#inst-altitude']) {
      assert.equal(await page.locator(id).isVisible(), true, `${id} shown (${query} ${viewport.width} px)`);
    }
    await frameForLatestView(page);
    await page.screenshot({ path: path.join(outDir, `compact-${viewport.width}.png`) });
    assert.deepEqual(page.errors, []);
    await page.close();
  }
  const wide = await open();
  assert.equal(await wide.locator('#minimap-box').isVisible(), true);
  assert.equal(await wide.locator('#plot-box').isVisible(), true);
  await wide.close();
});

test('URL parameters choose the mode and f; a malformed one is reported, not used', async () => {
  let page = await open('?mode=eob&f=60&role=observer');
  assert.equal(await page.evaluate(() => window.egoexo.state.mode), 'eob');
  await frameForLatestView(page);
  assert.equal(await page.evaluate(() => window.egoexo.stats.drawnMode), 'eob');
  assert.equal(await page.locator('#eob-f-value').textContent(), '60');
  await page.close();

  page = await open('?yaw=abc&distance=4');
  assert.equal(await page.locator('#toast').isVisible(), true);
  assert.match(await page.locator('#toast').textContent(), /ignored URL parameters: yaw=abc/);
  const c = await camera(page);
  assert.ok(Number.isFinite(c.yaw) && c.distance === 4, JSON.stringify(c));
  assert.deepEqual(page.errors, []);
  await page.close();
});

test('inside Cockpit\'s IFrame widget: asks for Depth and Heading and shows what Cockpit posts', async () => {
  const page = await browser.newPage({ viewport: { width: 900, height: 560 } });
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  // A stand-in for Cockpit's IFrame widget: it answers each listen request as Cockpit does
  // (src/components/widgets/IFrame.vue), posting the variable's value into the frame.
  await page.setContent(`<!doctype html><body style="margin:0">
    <iframe id="w" src="${server.url}?compact=1&depthVar=Depth&headingVar=Heading" width="480" height="360"></iframe>
    <script>
      window.requests = [];
      const values = { Depth: 12.3, Heading: 271.456 };
      window.addEventListener('message', (e) => {
        if (e.data?.type !== 'cockpit:listenToDatalakeVariables') return;
        window.requests.push(e.data.variable);
        document.getElementById('w').contentWindow.postMessage(
          { type: 'cockpit:datalakeVariable', variable: e.data.variable, value: values[e.data.variable] }, '*');
      });
    </script></body>`);
  await page.waitForFunction(() => window.requests.length >= 4, null, WAIT);
  assert.deepEqual((await page.evaluate(() => window.requests)).sort(), ['Depth', 'Heading', 'Pitch', 'Roll']);
  const frame = page.frameLocator('#w');
  await frame.locator('#hud-depth').filter({ hasText: '12.3' }).waitFor(WAIT);
  assert.equal(await frame.locator('#hud-depth').textContent(), '12.3');
  assert.equal(await frame.locator('#hud-heading').textContent(), '271.46');
  assert.equal(await frame.locator('#hud-depth').isVisible(), true);
  // Compact: our altitude, and Cockpit's depth with its unit, are in the instruments line.
  assert.equal(await frame.locator('#inst-altitude').isVisible(), true, 'our altitude beside them');
  await frame.locator('#inst-depth').filter({ hasText: 'DEPTH 12.3 m' }).waitFor(WAIT);
  const inner = page.frames().find((f) => f.url().startsWith(server.url));
  await inner.waitForFunction(() => window.egoexo?.stats.framesDrawn >= 2, null, WAIT);
  await page.screenshot({ path: path.join(outDir, 'cockpit-iframe.png') });
  assert.deepEqual(errors, []);
  await page.close();

  // Not in a frame: nothing is posted and the Cockpit rows stay hidden.
  const alone = await open();
  assert.equal(await alone.locator('#hud-depth').isVisible(), false);
  await alone.close();
});

test('a pilot\'s page inside Cockpit forwards the data lake\'s depth and attitude: a server with --telemetry page levels its world with them', async () => {
  // A recorded dive served in real time with --telemetry page; the pilot's page in a Cockpit
  // stand-in that posts Depth, Heading, Roll and Pitch as the vehicle would report them.
  const dive = path.join(outputDir(), 'cockpit-dive');
  fs.rmSync(dive, { recursive: true, force: true });
  execFileSync(SIM_BIN, ['--path', 'lawnmower', '--frames', '150', '--out', dive], { stdio: 'ignore' });
  process.env.EGOEXO_PILOT_TOKEN = 'cockpit-pilot-token';
  const own = await startServer(['--port', '0', '--images', path.join(dive, 'rgb.txt'), '--calib', path.join(dive, 'calib.yaml'), '--realtime', '--telemetry', 'page']);
  const page = await browser.newPage({ viewport: { width: 900, height: 560 } });
  try {
    await page.setContent(`<!doctype html><body style="margin:0">
      <iframe id="w" src="${own.url}?compact=1&role=pilot&token=cockpit-pilot-token" width="480" height="360"></iframe>
      <script>
        const values = { Depth: 8.9, Heading: 101.5, Roll: 0.4, Pitch: -0.6 };
        const listened = new Set();
        window.addEventListener('message', (e) => {
          if (e.data?.type === 'cockpit:listenToDatalakeVariables') listened.add(e.data.variable);
        });
        // Cockpit posts each variable as it changes; here, every 100 ms.
        setInterval(() => {
          for (const v of listened) document.getElementById('w').contentWindow.postMessage(
            { type: 'cockpit:datalakeVariable', variable: v, value: values[v] + Math.random() * 0.01 }, '*');
        }, 100);
      </script></body>`);
    const inner = () => page.frames().find((f) => f.url().startsWith(own.url));
    await page.waitForFunction(() => document.getElementById('w').contentWindow !== null, null, WAIT);
    await page.waitForTimeout(500);
    await inner().waitForFunction(() => window.egoexo?.state.role === 'pilot', null, WAIT);
    await inner().waitForFunction(() => window.egoexo?.state.scene?.world_up_source === 'attitude', null, { timeout: 30000 });
    assert.match(own.stderr(), /telemetry from the pilot's page/);
  } finally {
    await page.close();
    await own.stop();
  }
});

test('a lost connection shows a countdown banner; the reconnected page gets its mode and camera back', async () => {
  // A server of its own, restarted on the same port.
  let own = await startServer();
  const port = own.port;
  const page = await open('?mode=eob&f=20', { width: 800, height: 500 }, own.url);
  // Whatever fails, the server and the page go (a server left running held the test until its
  // 300 s timeout).
  try {
    await page.keyboard.press('1');
    await page.keyboard.press('ArrowLeft');
    await page.keyboard.press('ArrowUp');
    await page.keyboard.press('+');
    await pressAndFrame(page, '3');  // back to the trailing view: the mode to restore
    // A frame for an earlier orbit view may still be on its way (seen once on a loaded CI
    // machine): wait for the trailing view's own.
    await page.waitForFunction(() => window.egoexo.stats.drawnMode === 'eob', null, WAIT);
    const cam = await camera(page);
    const welcomes = await page.evaluate(() => window.egoexo.stats.welcomes);
    assert.equal(welcomes, 1);

    await own.stop();
    await page.waitForFunction(() => !document.getElementById('banner').hidden, null, WAIT);
    assert.match(await page.locator('#banner').textContent(), /^Connection lost — retrying (in \d+ s|now)\. The picture is not live\.$/);
    await page.screenshot({ path: path.join(outDir, 'reconnect-banner.png') });

    own = await restartServerOnPort(port);
    // Backoff is at most 8 s; give it two rounds.
    // A frame of the new session answering the view sent after its welcome.
    await page.waitForFunction((w) => window.egoexo.stats.welcomes > w && window.egoexo.state.session &&
        window.egoexo.stats.drawnWelcome === window.egoexo.stats.welcomes &&
        window.egoexo.stats.drawnSeq >= window.egoexo.stats.lastSeq, welcomes, { timeout: 30000 });
    assert.equal(await page.locator('#banner').isVisible(), false);
    assert.equal(await page.locator('#hud-link').textContent(), 'connected');
    assert.equal(await page.evaluate(() => window.egoexo.state.mode), 'eob');
    assert.equal(await page.evaluate(() => window.egoexo.stats.drawnMode), 'eob', 'the server renders the restored mode');
    assert.deepEqual(await camera(page), cam, 'the orbit camera survives');
    await pressAndFrame(page, '1');
    assert.equal(await page.evaluate(() => window.egoexo.stats.drawnMode), 'orbit');
    assert.deepEqual(page.errors, []);
  } finally {
    await page.close().catch(() => {});
    await own.stop();
  }
});

test('touch users get buttons for what keys do: help, reset, follow, map points, and the HUD\'s details', async () => {
  const page = await open('?yaw=100&pitch=30&distance=5', { width: 1024, height: 768 });
  // The debug rows are behind "details"; the link, the picture's age and the altitude are not.
  assert.equal(await page.locator('#hud-fps').isVisible(), false);
  assert.equal(await page.locator('#hud-age').isVisible(), true);
  await page.locator('#details-toggle').click();
  assert.equal(await page.locator('#hud-fps').isVisible(), true);
  assert.equal(await page.locator('#details-toggle').getAttribute('aria-pressed'), 'true');
  // ? opens the keys and gestures.
  await page.locator('#help-toggle').click();
  assert.equal(await page.locator('#help-overlay').isVisible(), true);
  await page.locator('#help-toggle').click();
  assert.equal(await page.locator('#help-overlay').isVisible(), false);
  // Follow off fixes the target; on again follows; reset goes back behind the ROV.
  const follow = page.locator('#presets button[data-action="follow"]');
  await follow.click();
  assert.equal(await page.locator('#hud-follow').textContent(), 'off');
  assert.equal(await follow.getAttribute('aria-pressed'), 'false');
  await follow.click();
  assert.equal(await page.locator('#hud-follow').textContent(), 'on');
  await page.locator('#presets button[data-action="reset"]').click();
  const c = await camera(page);
  assert.deepEqual([c.pitch, c.distance, c.target], [25, 3, null]);
  // Map points: the next view asks for them, and the server answers it.
  const points = page.locator('#presets button[data-action="points"]');
  await points.click();
  assert.equal(await points.getAttribute('aria-pressed'), 'true');
  assert.equal(await page.locator('#hud-points').textContent(), 'on');
  await frameForLatestView(page);
  assert.deepEqual(page.errors, []);
  await page.close();
});

test('the trailing view\'s vehicle is never under the controls: on small screens the picture moves down', async () => {
  for (const [query, viewport] of [['?mode=eob', { width: 960, height: 600 }], ['?mode=eob', { width: 390, height: 844 }],
    ['?mode=eob&compact=1', { width: 400, height: 300 }]]) {
    const what = `${viewport.width}x${viewport.height}${query}`;
    const page = await open(query, viewport);
    await page.waitForFunction(() => window.egoexo.stats.drawnMode === 'eob' && window.egoexo.stats.rovOnScreen, null, WAIT);
    await frameForLatestView(page);
    await page.waitForFunction((n) => window.egoexo.stats.framesDrawn > n, await page.evaluate(() => window.egoexo.stats.framesDrawn), WAIT);
    const { rov, shift, controls } = await page.evaluate(() => ({
      rov: window.egoexo.stats.rovOnScreen,
      shift: window.egoexo.state.pictureShiftPx,
      controls: [...document.querySelectorAll('#hud, #modes, #presets, #cues-legend')]
        .filter((el) => el.getBoundingClientRect().width > 0).map((el) => [el.id, el.getBoundingClientRect().toJSON()]),
    }));
    // The vehicle's upper half (a box of its size around where the frame's camera puts it).
    const box = { left: rov.x - rov.r, right: rov.x + rov.r, top: rov.y - rov.r, bottom: rov.y };
    for (const [id, b] of controls) {
      const over = b.left < box.right && b.right > box.left && b.top < box.bottom && b.bottom > box.top;
      assert.ok(!over, `${what}: #${id} ${JSON.stringify(b)} over the vehicle ${JSON.stringify(box)} (shift ${shift})`);
    }
    assert.ok(rov.y < viewport.height, `${what}: the vehicle at ${rov.y} is on screen`);
    console.log(`${what}: vehicle at ${rov.x.toFixed(0)}, ${rov.y.toFixed(0)}; picture moved ${shift.toFixed(0)} px`);
    await page.screenshot({ path: path.join(outDir, `trailing-${what.replace(/\?.*compact=1/, '-compact').replace(/\?.*$/, '')}.png`) });
    assert.deepEqual(page.errors, []);
    await page.close();
  }
});

test('the trailing view before the vehicle has gone far enough: the past frame without the vehicle, and a notice', async () => {
  const fresh = await startServer();  // a dive that has just begun
  try {
    const page = await open('?mode=eob', { width: 960, height: 600 }, fresh.url);
    await page.waitForFunction(() => window.egoexo.state.vehicleHidden === true, null, WAIT);
    assert.match(await page.locator('#view-status').textContent(), /not far enough back yet/);
    assert.equal(await page.locator('#view-status').isVisible(), true);
    // Once the buffer reaches 1.5 m back, the vehicle is drawn and the notice goes.
    await page.waitForFunction(() => window.egoexo.state.vehicleHidden === false && document.getElementById('view-status').hidden,
      null, { timeout: 40000 });
    assert.deepEqual(page.errors, []);
    await page.close();
  } finally {
    await fresh.stop();
  }
});

test('no panel overlaps another or leaves the viewport at a phone, a tablet and a 400x300 Cockpit frame', async () => {
  const panels = ['#hud', '#modes', '#presets', '#instruments', '#help', '#plot-box', '#minimap-box'];
  const overlapping = (a, b) => a.x < b.x + b.width && b.x < a.x + a.width && a.y < b.y + b.height && b.y < a.y + a.height;
  for (const [query, viewport, maxCover] of [['', { width: 390, height: 844 }, 0.25], ['', { width: 1024, height: 768 }, 0.3],
    ['?compact=1', { width: 400, height: 300 }, 0.45], ['?compact=1&mode=eob', { width: 400, height: 300 }, 0.5],
    ['?mode=eob', { width: 390, height: 844 }, 0.25]]) {
    const what = `${viewport.width}x${viewport.height}${query}`;
    const page = await open(query, viewport);
    await frameForLatestView(page);
    const boxes = [];
    for (const sel of panels) {
      if (await page.locator(sel).isVisible()) boxes.push([sel, await page.locator(sel).boundingBox()]);
    }
    assert.ok(boxes.some(([s]) => s === '#instruments') && boxes.some(([s]) => s === '#modes'), `${what}: ${boxes.map(([s]) => s)}`);
    let covered = 0;
    for (const [i, [sel, b]] of boxes.entries()) {
      assert.ok(b.x >= 0 && b.y >= 0 && b.x + b.width <= viewport.width + 0.5 && b.y + b.height <= viewport.height + 0.5,
        `${what}: ${sel} ${JSON.stringify(b)} leaves the viewport`);
      for (const [other, c] of boxes.slice(i + 1)) assert.ok(!overlapping(b, c), `${what}: ${sel} overlaps ${other}`);
      covered += b.width * b.height;
    }
    // The picture stays mostly visible (the issue found panels over 35-56 % of it).
    assert.ok(covered / (viewport.width * viewport.height) <= maxCover, `${what}: panels cover ${(100 * covered / (viewport.width * viewport.height)).toFixed(0)} %`);
    await page.screenshot({ path: path.join(outDir, `layout-${what.replace('?compact=1', '-compact').replace(/[?&]mode=/, '-')}.png`) });
    assert.deepEqual(page.errors, []);
    await page.close();
  }
});
