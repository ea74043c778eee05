// Frames per second delivered to many clients of one server (issue 7): N followers of one pilot
// camera, and K distinct cameras, 640x480, each asking 30 fps; 4 s per configuration.
//   node tests/bench/clients.mjs        (prints markdown table rows)
import { startServer } from '../lib/server.mjs';
import { Client, connect } from '../lib/client.mjs';
import { view, hello } from '../../proto/js/protocol.js';

process.env.EGOEXO_PILOT_TOKEN = 'bench-pilot-token';
// No observer camera cap: K distinct cameras are what is measured.
const server = await startServer(['--demo', '--poses', 'truth', '--port', '0', '--observer-cameras', '0']);
const settle = (ms) => new Promise((r) => setTimeout(r, ms));

async function measure(clients, ms = 4000) {
  const start = clients.map((c) => c.frames.length);
  await settle(ms);
  const fps = clients.map((c, i) => (c.frames.length - start[i]) / (ms / 1000));
  fps.sort((a, b) => a - b);
  return { min: fps[0], median: fps[Math.floor(fps.length / 2)] };
}

const base = { width: 640, height: 480, quality: 80, max_fps: 30 };
for (const n of [1, 4, 16, 64]) {
  const pilot = new Client(server.wsUrl);
  await pilot.open();
  pilot.send(hello('pilot', 'pilot', 'bench-pilot-token'));
  await pilot.waitText('welcome');
  pilot.send(view({ seq: 1, ...base }));
  const followers = await Promise.all(Array.from({ length: n }, () => connect(server.wsUrl)));
  followers.forEach((f) => f.send(view({ seq: 1, mode: 'follow', session: 'pilot' })));
  await settle(1500);
  const r = await measure(followers);
  const p = await measure([pilot], 2000);
  console.log(`| ${n} followers of one camera | ${p.median.toFixed(1)} | ${r.median.toFixed(1)} | ${r.min.toFixed(1)} |`);
  [pilot, ...followers].forEach((c) => c.close());
  await settle(500);
}
for (const k of [1, 2, 4, 8]) {
  const clients = await Promise.all(Array.from({ length: k }, () => connect(server.wsUrl)));
  clients.forEach((c, i) => c.send(view({ seq: 1, ...base, yaw: i * 45 })));
  await settle(1500);
  const r = await measure(clients);
  console.log(`| ${k} distinct cameras | – | ${r.median.toFixed(1)} | ${r.min.toFixed(1)} |`);
  clients.forEach((c) => c.close());
  await settle(500);
}
await server.stop();
