// A client's frame rate while ten others stop reading (issue 22: ten clients that never read,
// each asking 1920x1080 at q100 and 60 fps, took another client from 30.1 to 7.2 fps for the
// 5 s before they were closed). The watcher is a pilot at 640x480 asking 30 fps; the stalled
// ones are observers (capped to 1280x720 at 15) whose sockets are paused after their first
// frame, so the kernel's buffers fill and then nothing is read. Rates over the 4 s before and
// the 4.5 s after they stall; then how soon the server has closed them (it closes a client
// that has taken nothing for 5 s, once its socket's buffers are full).
//   node tests/bench/stalls.mjs
import { startServer } from '../lib/server.mjs';
import { Client, connect } from '../lib/client.mjs';
import { view, hello } from '../../proto/js/protocol.js';

process.env.EGOEXO_PILOT_TOKEN = 'bench-pilot-token';
const settle = (ms) => new Promise((r) => setTimeout(r, ms));
// No observer camera cap: every stalled client gets a camera of its own (the worst case).
const server = await startServer(['--demo', '--poses', 'truth', '--port', '0', '--observer-cameras', '0']);
const watcher = new Client(server.wsUrl);
await watcher.open();
watcher.send(hello('pilot', 'watcher', 'bench-pilot-token'));
await watcher.waitText('welcome');
watcher.send(view({ seq: 1, width: 640, height: 480, quality: 80, max_fps: 30 }));
await settle(1500);
const count = async (ms) => {
  const start = watcher.frames.length;
  await settle(ms);
  return (watcher.frames.length - start) / (ms / 1000);
};
const before = await count(4000);
const stalled = await Promise.all(Array.from({ length: 10 }, () => connect(server.wsUrl)));
stalled.forEach((c, i) => c.send(view({ seq: 1, width: 1920, height: 1080, quality: 100, max_fps: 60, yaw: i * 36 })));
await Promise.all(stalled.map((c) => c.waitFrame(1, 10000)));
stalled.forEach((c) => c.ws._socket.pause());  // stop reading: the kernel buffers fill
const during = await count(4500);
// A paused socket does not see its close: ask the server how many it dropped as slow.
const dropped = async () => {
  const text = await (await fetch(server.url + 'metrics')).text();
  return Number(text.match(/^egoexo_clients_dropped_slow_total (\d+)/m)?.[1] ?? 0);
};
const t0 = Date.now();
while ((await dropped()) < 10 && Date.now() - t0 < 15000) await settle(100);
const closed = await dropped();
const closedAfter = ((Date.now() - t0) / 1000 + 4.5).toFixed(1);
console.log(`| watcher fps before | while 10 stall | ratio | stalled clients closed by the server |`);
console.log(`| --- | --- | --- | --- |`);
console.log(`| ${before.toFixed(1)} | ${during.toFixed(1)} | ${(during / before).toFixed(2)} | ${closed} of 10, all within ${closedAfter} s of stalling |`);
watcher.close();
stalled.forEach((c) => c.ws.terminate());
await server.stop();
