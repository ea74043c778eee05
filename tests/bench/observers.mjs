// The pilot's frame rate while observers ask for many distinct, large views (issue 22: sixteen
// 1920x1080 observer cameras took the pilot from 30 to 0.6 fps). Three servers: no limit (render
// share 1, no camera cap), the render budget alone (share 0.5, no cap), and the defaults (share
// 0.5, at most 4 observer cameras: the others get `busy` and no frames). For each, 0, 4 and 16
// observers: the pilot at 640x480 asking 30 fps, each observer a camera of its own at 1920x1080
// asking 60 fps (capped to 1280x720 at 15). 4 s each, after 1.5 s to settle; same machine, same
// run. Observer fps are over the observers that were not refused.
//   node tests/bench/observers.mjs        (prints markdown table rows)
import { startServer } from '../lib/server.mjs';
import { Client, connect } from '../lib/client.mjs';
import { view, hello } from '../../proto/js/protocol.js';

process.env.EGOEXO_PILOT_TOKEN = 'bench-pilot-token';
const settle = (ms) => new Promise((r) => setTimeout(r, ms));
const rate = async (clients, ms) => {
  const start = clients.map((c) => c.frames.length);
  await settle(ms);
  const fps = clients.map((c, i) => (c.frames.length - start[i]) / (ms / 1000)).sort((a, b) => a - b);
  return { median: fps[Math.floor(fps.length / 2)] ?? 0, min: fps[0] ?? 0 };
};

console.log('| observer render share | observer cameras | observers (refused) | pilot fps | observer fps, median / min | observer frame size |');
console.log('| --- | --- | --- | --- | --- | --- |');
for (const [share, cameras] of [['1', '0'], ['0.5', '0'], ['0.5', '4']]) {
  const server = await startServer(['--demo', '--poses', 'truth', '--port', '0', '--observer-render-share', share,
    '--observer-cameras', cameras]);
  for (const n of [0, 4, 16]) {
    const pilot = new Client(server.wsUrl);
    await pilot.open();
    pilot.send(hello('pilot', 'pilot', 'bench-pilot-token'));
    await pilot.waitText('welcome');
    pilot.send(view({ seq: 1, width: 640, height: 480, quality: 80, max_fps: 30 }));
    const observers = await Promise.all(Array.from({ length: n }, () => connect(server.wsUrl)));
    observers.forEach((c, i) => c.send(view({ seq: 1, width: 1920, height: 1080, quality: 80, max_fps: 60, yaw: i * (360 / n) })));
    await settle(1500);
    const served = observers.filter((c) => !c.texts.some((m) => m.type === 'error' && m.code === 'busy'));
    const [p, o] = await Promise.all([rate([pilot], 4000), rate(served, 4000)]);
    const size = served[0]?.frames.at(-1)?.header;
    console.log(`| ${share} | ${cameras === '0' ? 'no limit' : cameras} | ${n} (${n - served.length}) | ${p.median.toFixed(1)} | ${served.length ? `${o.median.toFixed(1)} / ${o.min.toFixed(1)}` : '–'} | ${size ? `${size.width}x${size.height}` : '–'} |`);
    [pilot, ...observers].forEach((c) => c.close());
    await settle(800);
  }
  await server.stop();
}
