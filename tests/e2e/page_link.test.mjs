// The page is honest about its link (issue 23), in a real browser against real servers: the
// picture's age on the server's clock, an fps that falls to 0 when frames stop, a persistent
// banner when the hello is refused or the server is gone, and --tokens FILE keeping a pilot's URL
// valid across a restart. Screenshots go to $EGOEXO_TEST_OUTPUT/e2e. No timing is asserted
// beyond the bounds (the age within 20 ms of the header's own, fps 0 within 2 s).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { startServer, restartServerOnPort, DEMO_ARGS } from '../lib/server.mjs';
import { launchBrowser, outputDir } from '../lib/browser.mjs';

const outDir = outputDir('e2e');
const WAIT = { timeout: 20000 };
let browser;
before(async () => {
  // --tokens and the environment's tokens may not both be set.
  for (const v of ['EGOEXO_PILOT_TOKEN', 'EGOEXO_TRAINER_TOKEN', 'EGOEXO_OBSERVER_TOKEN']) delete process.env[v];
  browser = await launchBrowser();
});
after(async () => { await browser?.close(); });

async function open(url, { frames = true } = {}) {
  const context = await browser.newContext({ viewport: { width: 960, height: 600 } });
  const page = await context.newPage();
  page.errors = [];
  page.on('pageerror', (e) => page.errors.push(e.message));
  await page.goto(url);
  if (frames) await page.waitForFunction(() => window.egoexo?.stats.framesDrawn >= 2, null, WAIT);
  page.done = () => context.close();
  return page;
}
const text = (page, sel) => page.locator(sel).textContent();

test('the picture\'s age is on the server\'s clock: within 20 ms of the header\'s own timing', async () => {
  const server = await startServer();
  try {
    const page = await open(server.url);
    await page.waitForFunction(() => window.egoexo.state.clock.synced, null, WAIT);
    // At each frame's arrival: our age (server clock now - capture) against the header's sent -
    // capture, which leaves out only the loopback transit and the page's event delay.
    const diffs = [];
    for (let i = 0; i < 15; ++i) {
      const seen = await page.evaluate(() => window.egoexo.stats.framesReceived);
      await page.waitForFunction((n) => window.egoexo.stats.framesReceived > n, seen, WAIT);
      const { arrivalAgeMs, headerAgeMs } = await page.evaluate(() => window.egoexo.stats);
      diffs.push(arrivalAgeMs - headerAgeMs);
    }
    diffs.sort((a, b) => a - b);
    const median = diffs[Math.floor(diffs.length / 2)];
    assert.ok(Math.abs(median) < 20, `age - header age: median ${median.toFixed(1)} ms of ${diffs.map((d) => d.toFixed(1))}`);
    assert.match(await text(page, '#hud-age'), /^\d+ ms$/);
    assert.equal(await page.evaluate(() => window.egoexo.stats.stale), false);
    assert.deepEqual(page.errors, []);
    await page.done();
  } finally {
    await server.stop();
  }
});

test('when the server dies the fps reads 0 within 2 s, a banner says the picture is not live and its edge turns red', async () => {
  const server = await startServer();
  const page = await open(server.url);
  try {
    await page.waitForFunction(() => Number(document.getElementById('hud-fps').textContent) > 0, null, WAIT);
    server.proc.kill('SIGKILL');
    const killedAt = Date.now();
    await page.waitForFunction(() => document.getElementById('hud-fps').textContent === '0', null, { timeout: 2000 });
    const zeroAfterMs = Date.now() - killedAt;
    assert.ok(zeroAfterMs <= 2000, `fps 0 after ${zeroAfterMs} ms`);
    await page.waitForFunction(() => !document.getElementById('banner').hidden, null, WAIT);
    assert.match(await text(page, '#banner'), /Connection lost — retrying .* The picture is not live\./);
    assert.match(await text(page, '#hud-link'), /^lost; retrying in \d+ s$|^connecting…$/);
    assert.equal(await page.evaluate(() => document.getElementById('view').classList.contains('stale')), true);
    // The age keeps growing: it is not the last frame's.
    const a = await page.evaluate(() => window.egoexo.state.pictureAgeMs);
    await new Promise((r) => setTimeout(r, 600));
    const b = await page.evaluate(() => window.egoexo.state.pictureAgeMs);
    assert.ok(b > a + 300, `age ${a} -> ${b}`);
    await page.screenshot({ path: path.join(outDir, 'link-lost.png') });
  } finally {
    await page.done();
    await server.stop();
  }
});

test('a refused token gets a banner that stays, not "connected"; --tokens FILE keeps the pilot\'s URL valid across a restart', async () => {
  const file = path.join(process.env.EGOEXO_TEST_OUTPUT ?? '/tmp', 'page-link-tokens.json');
  fs.rmSync(file, { force: true });
  let server = await startServer([...DEMO_ARGS, '--port', '0', '--tokens', file]);
  const pages = [];
  try {
    const tokens = JSON.parse(fs.readFileSync(file, 'utf8'));
    assert.equal(fs.statSync(file).mode & 0o777, 0o600);
    // A wrong token: refused, said in a banner for as long as it holds, never "connected".
    const wrong = await open(`${server.url}?role=pilot&token=not-the-pilot-token-0000`, { frames: false });
    pages.push(wrong);
    await wrong.waitForFunction(() => window.egoexo.state.linkStatus.state === 'refused', null, WAIT);
    assert.equal(await text(wrong, '#hud-link'), 'refused');
    assert.match(await text(wrong, '#banner'), /^Refused by the server: role 'pilot' needs its token.*ask for the current URL/);
    await new Promise((r) => setTimeout(r, 6000));  // the old toast was gone after 5 s
    assert.equal(await wrong.locator('#banner').isVisible(), true);
    assert.equal(await text(wrong, '#hud-link'), 'refused');
    assert.equal(await wrong.evaluate(() => document.getElementById('view').classList.contains('stale')), true);
    await wrong.screenshot({ path: path.join(outDir, 'link-refused.png') });

    // The pilot's URL from the file; the server restarts on the same port with the same file.
    const pilot = await open(`${server.url}?role=pilot&token=${tokens.pilot}`);
    pages.push(pilot);
    assert.equal(await text(pilot, '#hud-role'), 'pilot');
    const port = server.port;
    await server.stop();
    await pilot.waitForFunction(() => window.egoexo.state.linkStatus.state === 'lost', null, WAIT);
    server = await restartServerOnPort(port, 6, ['--tokens', file]);
    await pilot.waitForFunction(() => window.egoexo.state.linkStatus.state === 'welcomed' &&
      window.egoexo.stats.welcomes >= 2, null, { timeout: 30000 });
    assert.equal(await text(pilot, '#hud-link'), 'connected');
    assert.equal(await text(pilot, '#hud-role'), 'pilot');
    assert.equal(await pilot.locator('#banner').isVisible(), false);
    assert.deepEqual(pilot.errors, []);
  } finally {
    for (const p of pages) await p.done().catch(() => {});
    await server.stop();
  }
});
