// The instruments and the clearance alarm over the picture (issue 23), in a real browser against
// the real server: the dive demo (--path dive) glides down to 0.12 m above the floor; with
// --clearance-m 1 the scene's alarm turns on below 1 m and the page shows it with the same scene
// message. Screenshots go to $EGOEXO_TEST_OUTPUT/e2e.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { startServer, DEMO_ARGS } from '../lib/server.mjs';
import { connect } from '../lib/client.mjs';
import { launchBrowser, outputDir } from '../lib/browser.mjs';

const outDir = outputDir('e2e');
const PILOT_TOKEN = 'instruments-pilot-token';
const recordings = path.join(outDir, 'instruments-recordings');
let server, browser;
before(async () => {
  process.env.EGOEXO_PILOT_TOKEN = PILOT_TOKEN;
  fs.rmSync(recordings, { recursive: true, force: true });
  server = await startServer([...DEMO_ARGS, '--path', 'dive', '--clearance-m', '1', '--port', '0',
    '--recordings', recordings]);
  browser = await launchBrowser();
});
after(async () => {
  await browser?.close();
  await server?.stop();
});

test('the dive demo drives the altitude below the clearance: the scene\'s alarm and the page\'s overlay show it with the same message', async () => {
  const watcher = await connect(server.wsUrl);  // every scene message, as any client sees it
  const page = await browser.newPage({ viewport: { width: 960, height: 600 } });
  const errors = [];
  page.on('pageerror', (e) => errors.push(e.message));
  await page.goto(server.url);
  await page.waitForFunction(() => window.egoexo?.state.scene, null, { timeout: 20000 });
  // The instruments, with units, before the descent.
  assert.match(await page.locator('#inst-heading').textContent(), /^HDG \d{3}° \(map\)$/);
  assert.match(await page.locator('#inst-altitude').textContent(), /^ALT \d+\.\d\d m$/);
  assert.match(await page.locator('#inst-attitude').textContent(), /^PITCH [+−]\d+° ROLL [+−]\d+°$/);
  assert.match(await page.locator('#inst-clock').textContent(), /^DIVE \d+:\d\d$/);
  assert.equal(await page.locator('#alarm').isVisible(), false);
  // The descent (about 16 s to 1 m).
  await page.waitForFunction(() => window.egoexo.state.scene?.alarm?.clearance === true, null, { timeout: 40000 });
  await page.waitForFunction(() => window.egoexo.stats.alarmLog.filter((e) => e.clearance).length >= 3, null, { timeout: 10000 });
  const log = await page.evaluate(() => window.egoexo.stats.alarmLog);
  // Every scene the page got: the overlay showed exactly what that message said, at once.
  for (const e of log) assert.equal(e.shown, e.clearance, `scene ${e.version}: alarm ${e.clearance}, shown ${e.shown}`);
  assert.ok(log.some((e) => !e.clearance) || log.length === 64, 'the log spans the change');
  assert.match(await page.locator('#alarm').textContent(), /^CLEARANCE 0\.\d\d m \(below 1\.00 m\)/);
  assert.equal(await page.evaluate(() => document.body.classList.contains('alarm')), true);
  await page.screenshot({ path: path.join(outDir, 'clearance-alarm.png') });
  // The server's side: every scene's alarm agrees with its altitude and threshold.
  const scenes = watcher.texts.filter((m) => m.type === 'scene' && typeof m.altitude_m === 'number');
  assert.ok(scenes.some((m) => m.alarm.clearance) && scenes.some((m) => !m.alarm.clearance));
  for (const m of scenes) {
    assert.equal(m.alarm.clearance_m, 1);
    assert.equal(m.alarm.clearance, m.altitude_m < 1, `version ${m.version}: altitude ${m.altitude_m}`);
    assert.equal(m.alarm.active, m.alarm.clearance || ['blown_out', 'black'].includes(m.alarm.camera));
    assert.ok(['ok', 'blown_out', 'black'].includes(m.alarm.camera), m.alarm.camera);
  }
  assert.deepEqual(errors, []);
  watcher.close();
  await page.close();
});

test('REC from the pilot\'s page: every page shows REC and its time until the pilot stops it', async () => {
  const open = async (query) => {
    const page = await browser.newPage({ viewport: { width: 960, height: 600 } });
    page.errors = [];
    page.on('pageerror', (e) => page.errors.push(e.message));
    await page.goto(server.url + query);
    await page.waitForFunction(() => window.egoexo?.state.scene && window.egoexo.state.session, null, { timeout: 20000 });
    return page;
  };
  const pilot = await open(`?role=pilot&token=${PILOT_TOKEN}`);
  const observer = await open('');
  await pilot.waitForFunction(() => !document.getElementById('rec-toggle').hidden, null, { timeout: 10000 });
  assert.equal(await observer.locator('#rec-toggle').isVisible(), false, 'observers cannot record');
  assert.equal(await observer.locator('#inst-rec').textContent(), '');
  await pilot.locator('#rec-toggle').click();
  for (const page of [pilot, observer]) {
    await page.waitForFunction(() => /^REC 0:0[2-9]$/.test(document.getElementById('inst-rec').textContent), null, { timeout: 15000 });
  }
  assert.equal(await pilot.locator('#rec-toggle').textContent(), '■ stop rec');
  assert.equal(await pilot.locator('#rec-toggle').getAttribute('aria-pressed'), 'true');
  await observer.screenshot({ path: path.join(outDir, 'rec-observer.png') });
  await pilot.locator('#rec-toggle').click();
  await observer.waitForFunction(() => document.getElementById('inst-rec').textContent === '', null, { timeout: 10000 });
  assert.equal(await pilot.locator('#rec-toggle').textContent(), '● rec');
  // One recording folder, with the frames of those seconds.
  const folders = fs.readdirSync(recordings);
  assert.equal(folders.length, 1);
  assert.ok(fs.readFileSync(path.join(recordings, folders[0], 'frames.csv'), 'utf8').split('\n').length > 20);
  assert.deepEqual(pilot.errors, []);
  assert.deepEqual(observer.errors, []);
  await pilot.close();
  await observer.close();
});
