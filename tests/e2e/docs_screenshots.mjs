// Takes the README's screenshots from the real page against a fresh demo server: at a desktop's
// 960x600 (docs/orbit.jpg, camera.jpg, trailing.jpg, pip.jpg, cues.jpg), a phone's 390x844
// (phone.jpg) and Cockpit's 400x300 IFrame widget (cockpit.jpg):
//   node e2e/docs_screenshots.mjs        (from tests/)
// Not a test (node --test e2e/ does not run it: it writes into docs/); the same page at the same
// sizes is what the e2e tests measure (page_more: no overlaps, the vehicle clear). Chromium
// writes the JPEGs itself, at quality 82.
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
async function shot(name, query, { settle = 3000, before, viewport = { width: 960, height: 600 } } = {}) {
  const page = await browser.newPage({ viewport });
  await page.goto(server.url + query);
  await page.waitForFunction(() => window.egoexo?.stats.framesDrawn >= 5 && window.egoexo.state.scene, null, WAIT);
  if (before) await before(page);
  await page.waitForTimeout(settle);
  const seq = await page.evaluate(() => window.egoexo.stats.lastSeq);
  await page.waitForFunction((s) => window.egoexo.stats.drawnSeq >= s, seq, WAIT);
  await page.screenshot({ path: path.join(outDir, `${name}.png`) });
  await page.screenshot({ path: path.join(docs, `${name}.jpg`), type: 'jpeg', quality: 82 });
  await page.close();
  console.log(`docs/${name}.jpg`);
}

try {
  await shot('camera', '?mode=ego');
  // The rest once the buffer is full and the fused ground has grown: at least 8 s of dive (the
  // trailing view at f = 100), with margin.
  await new Promise((r) => setTimeout(r, Math.max(0, 14000 - (Date.now() - started))));
  await shot('orbit', '?pitch=35&distance=5');  // follow mode, above and behind the ROV
  await shot('trailing', '?mode=eob&f=100');
  await shot('cues', '?pitch=35&distance=6&grid=1');
  await shot('phone', '?mode=eob', { viewport: { width: 390, height: 844 } });
  await shot('cockpit', '?compact=1&pitch=35&distance=5', { viewport: { width: 400, height: 300 } });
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
