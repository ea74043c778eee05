// Takes the README's screenshots (docs/orbit.jpg, camera.jpg, trailing.jpg, pip.jpg) at 960x600
// from the real page against a fresh demo server: node e2e/docs_screenshots.mjs (from tests/).
// Not a test (node --test e2e/ does not run it). PNGs go to $EGOEXO_TEST_OUTPUT/docs, then
// /usr/bin/convert writes them as JPEG at quality 82.
import { execFileSync } from 'node:child_process';
import path from 'node:path';
import { startServer, SOURCE_DIR } from '../lib/server.mjs';
import { launchBrowser, outputDir } from '../lib/browser.mjs';

const outDir = outputDir('docs');
const docs = path.join(SOURCE_DIR, 'docs');
const WAIT = { timeout: 30000 };
const server = await startServer();
const started = Date.now();
const browser = await launchBrowser();

// Opens the page, waits for the scene and a frame answering the latest view, then `settle` ms
// more of frames (the ROV in view, the HUD's numbers filled in).
async function shot(name, query, { settle = 3000, before } = {}) {
  const page = await browser.newPage({ viewport: { width: 960, height: 600 } });
  await page.goto(server.url + query);
  await page.waitForFunction(() => window.egoexo?.stats.framesDrawn >= 5 && window.egoexo.state.scene, null, WAIT);
  if (before) await before(page);
  await page.waitForTimeout(settle);
  const seq = await page.evaluate(() => window.egoexo.stats.lastSeq);
  await page.waitForFunction((s) => window.egoexo.stats.drawnSeq >= s, seq, WAIT);
  const png = path.join(outDir, `${name}.png`);
  await page.screenshot({ path: png });
  await page.close();
  execFileSync('/usr/bin/convert', [png, '-quality', '82', path.join(docs, `${name}.jpg`)]);
  console.log(`docs/${name}.jpg`);
}

try {
  await shot('camera', '?mode=ego');
  // The rest once the buffer is full and the fused ground has grown: at least 8 s of dive (the
  // trailing view at f = 100), with margin.
  await new Promise((r) => setTimeout(r, Math.max(0, 14000 - (Date.now() - started))));
  await shot('orbit', '?pitch=35&distance=5');  // follow mode, above and behind the ROV
  await shot('trailing', '?mode=eob&f=100');
  await shot('pip', '?pitch=35&distance=5', {
    before: async (page) => {
      await page.keyboard.press('p');
      await page.waitForFunction(() => window.egoexo.pip.stats.framesDrawn >= 3, null, WAIT);
    },
  });
} finally {
  await browser.close();
  await server.stop();
}
