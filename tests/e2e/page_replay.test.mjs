// Replaying a recorded dive in the real page (issue 9): a short demo dive is recorded
// (--record), then replayed (--replay); the pilot's playback bar shows the dive time, pause and
// seek act on it, and an observer's page shows the same frame. Real browser, real server.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { startServer } from '../lib/server.mjs';
import { frameForLatestView, launchBrowser, outputDir } from '../lib/browser.mjs';

const outDir = outputDir('e2e');
const WAIT = { timeout: 20000 };
const PILOT_TOKEN = 'replay-pilot-token';
const rec = path.join(outDir, 'replay-recording');
let server;
let browser;

before(async () => {
  process.env.EGOEXO_PILOT_TOKEN = PILOT_TOKEN;
  fs.rmSync(rec, { recursive: true, force: true });
  const live = await startServer(['--demo', '--port', '0', '--record', rec]);
  const csv = path.join(rec, 'frames.csv');
  const deadline = Date.now() + 20000;
  while ((!fs.existsSync(csv) || fs.readFileSync(csv, 'utf8').split('\n').length < 60) && Date.now() < deadline) {
    await new Promise((r) => setTimeout(r, 100));
  }
  await live.stop();  // SIGTERM: the recording is closed cleanly
  server = await startServer(['--port', '0', '--replay', rec]);
  browser = await launchBrowser();
});
after(async () => {
  await browser?.close();
  await server?.stop();
});

async function open(query) {
  const page = await browser.newPage({ viewport: { width: 960, height: 600 } });
  page.errors = [];
  page.on('pageerror', (e) => page.errors.push(e.message));
  await page.goto(server.url + query);
  await page.waitForFunction(() => window.egoexo?.stats.framesDrawn >= 2 && window.egoexo.state.scene, null, WAIT);
  return page;
}

test('the pilot pauses and seeks a replay; every page shows that dive time', async () => {
  const pilot = await open(`?role=pilot&token=${PILOT_TOKEN}&mode=ego`);
  await pilot.waitForFunction(() => document.getElementById('hud-role').textContent === 'pilot', null, WAIT);
  // The token has left the address bar (issue 22); the rest of the query stays, and a reload
  // is still the pilot (the tab's sessionStorage kept the token).
  assert.doesNotMatch(pilot.url(), /token/);
  assert.match(pilot.url(), /\?role=pilot&mode=ego$/);
  await pilot.reload();
  await pilot.waitForFunction(() => document.getElementById('hud-role').textContent === 'pilot', null, WAIT);
  assert.equal(await pilot.locator('#playback').isVisible(), true);
  await pilot.waitForFunction(() => /^▶ \d+:\d\d \/ \d+:\d\d$/.test(document.getElementById('playback-time').textContent), null, WAIT);
  await pilot.locator('#playback button[data-action="pause"]').click();
  await pilot.waitForFunction(() => window.egoexo.state.scene.playback?.playing === false, null, WAIT);
  await pilot.locator('#seek-t').fill('1');
  await pilot.locator('#playback button[data-action="seek"]').click();
  await pilot.waitForFunction(() => Math.abs(window.egoexo.state.scene.playback.t_s - 1) < 1e-6, null, WAIT);
  assert.match(await pilot.locator('#playback-time').textContent(), /^❚❚ 0:01 \/ /);
  await frameForLatestView(pilot);
  // An observer sees the same paused dive time and who moved it, on the timeline, without its
  // controls (issue 23: students saw neither).
  const observer = await open('');  // orbit: rendered for every scene version, paused or not
  await observer.waitForFunction(() => Math.abs(window.egoexo.state.scene?.playback?.t_s - 1) < 1e-6, null, WAIT);
  assert.equal(await observer.locator('#playback').isVisible(), true);
  assert.match(await observer.locator('#playback-time').textContent(), /^❚❚ 0:01 \/ /);
  assert.match(await observer.locator('#playback-by').textContent(), /^moved by pilot /);
  assert.equal(await observer.locator('#scrub').isDisabled(), true);
  for (const id of ['#playback button[data-action="play"]', '#bookmark-add', '#bookmark-jump', '#seek-t'])
    assert.equal(await observer.locator(id).isVisible(), false, `${id} is the pilot's and trainer's`);
  assert.equal(await pilot.locator('#scrub').isDisabled(), false);
  // Students see the dive clock and that it is paused (issue 23).
  await observer.waitForFunction(() => document.getElementById('inst-playback').textContent === 'PAUSED', null, WAIT);
  assert.equal(await observer.locator('#inst-clock').textContent(), 'DIVE 0:01');
  assert.equal(await pilot.locator('#inst-playback').textContent(), 'PAUSED');
  // The pilot bookmarks this moment: both pages list it and mark it on the bar; from the start,
  // a click on the mark moves everyone back to it.
  await pilot.locator('#bookmark-label').fill('first metre');
  await pilot.locator('#bookmark-add').click();
  for (const page of [pilot, observer]) {
    await page.waitForFunction(() => document.querySelectorAll('#bookmark-marks .mark').length === 1 &&
      [...document.querySelectorAll('#bookmarks option')].some((o) => / first metre \(pilot /.test(o.textContent)), null, WAIT);
  }
  await pilot.locator('#seek-t').fill('0');
  await pilot.locator('#playback button[data-action="seek"]').click();
  await observer.waitForFunction(() => window.egoexo.state.scene.playback.t_s === 0, null, WAIT);
  await observer.locator('#bookmark-marks .mark').click();  // a student's click does nothing
  await new Promise((r) => setTimeout(r, 500));
  assert.equal(await observer.evaluate(() => window.egoexo.state.scene.playback.t_s), 0);
  await pilot.locator('#bookmark-marks .mark').click();
  await observer.waitForFunction(() => Math.abs(window.egoexo.state.scene.playback.t_s - 1) < 1e-6 &&
    /^jumped by pilot /.test(document.getElementById('playback-by').textContent), null, WAIT);
  // The scrub bar moves everyone too.
  await pilot.locator('#scrub').fill('2');
  await observer.waitForFunction(() => Math.abs(window.egoexo.state.scene.playback.t_s - 2) < 1e-6, null, WAIT);
  assert.match(await observer.locator('#playback-time').textContent(), /^❚❚ 0:02 \/ /);
  await pilot.screenshot({ path: path.join(outDir, 'replay-pilot.png') });
  await observer.screenshot({ path: path.join(outDir, 'replay-observer.png') });
  assert.deepEqual(pilot.errors, []);
  assert.deepEqual(observer.errors, []);
  await pilot.close();
  await observer.close();
});
