// Recorded dives for the tests: record a simulator output folder through the real server, and
// read a recording's frames.csv.
import fs from 'node:fs';
import path from 'node:path';
import { startServer } from './server.mjs';
import { connect } from './client.mjs';

// Serves `dive` (an egoexo-sim output: rgb.txt, calib.yaml) with --record `out` until the input
// ends; `extra`: more server flags.
export async function recordInput(dive, out, extra = []) {
  const live = await startServer(['--port', '0', '--images', path.join(dive, 'rgb.txt'), '--calib', path.join(dive, 'calib.yaml'), ...extra, '--record', out]);
  try {
    const c = await connect(live.wsUrl);
    await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.tracking_state === 'ended'), 'the end of the input', 60000);
    c.close();
  } finally {
    await live.stop();
  }
}

// frames.csv rows as objects (numbers parsed).
export function readFrames(dir) {
  const [header, ...rows] = fs.readFileSync(path.join(dir, 'frames.csv'), 'utf8').trim().split('\n');
  const keys = header.split(',');
  return rows.map((r) => Object.fromEntries(r.split(',').map((v, i) => [keys[i], Number.isNaN(Number(v)) ? v : Number(v)])));
}
