// Headless Debian Chromium driven by playwright-core (no browser download: the system one).
import fs from 'node:fs';
import path from 'node:path';
import { chromium } from 'playwright-core';
import { SOURCE_DIR } from './server.mjs';

export const CHROMIUM = process.env.CHROMIUM ?? '/usr/bin/chromium';

export function launchBrowser() {
  return chromium.launch({
    executablePath: CHROMIUM,
    headless: true,
    args: ['--no-sandbox', '--disable-gpu', '--disable-background-networking', '--disable-quic',
      '--no-first-run', '--disable-component-update', '--disable-sync', '--no-proxy-server'],
  });
}

// Where a browser test saves its screenshots: $EGOEXO_TEST_OUTPUT/NAME (default test-output/).
export function outputDir(name = 'e2e') {
  const dir = path.join(process.env.EGOEXO_TEST_OUTPUT ?? path.join(SOURCE_DIR, 'test-output'), name);
  fs.mkdirSync(dir, { recursive: true });
  return dir;
}

// Waits until a frame answering the newest view the page's main connection sent has been
// drawn (the page's window.egoexo.stats hooks); returns that view's seq.
export async function frameForLatestView(page, timeout = 20000) {
  const seq = await page.evaluate(() => window.egoexo.stats.lastSeq);
  await page.waitForFunction((s) => window.egoexo.stats.drawnSeq >= s, seq, { timeout });
  return seq;
}
