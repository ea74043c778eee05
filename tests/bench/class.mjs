// A class of 20 observers on one Wi-Fi link (issue 23): what the observers' frames cost in
// bandwidth, with no limit and with --observer-mbit-s. The pilot flies a 1280x720 orbit view at
// 30 fps; 4 observers orbit on cameras of their own (the --observer-cameras default) and 16
// follow the pilot's frames, as a class does; every observer asks for 1280x720 at 15 fps. 6 s
// each, after 2 s to settle; same machine, same run. Bytes are counted as they arrive
// (header and JPEG), fps over the observers.
//   node tests/bench/class.mjs        (prints markdown table rows)
import { startServer } from '../lib/server.mjs';
import { Client, connect } from '../lib/client.mjs';
import { view, hello, FRAME_HEADER_BYTES } from '../../proto/js/protocol.js';

process.env.EGOEXO_PILOT_TOKEN = 'bench-pilot-token';
const settle = (ms) => new Promise((r) => setTimeout(r, ms));
const bytes = (c) => c.frames.reduce((sum, f) => sum + FRAME_HEADER_BYTES + f.header.jpegBytes, 0);
const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)] ?? 0;

console.log('| --observer-mbit-s | observers\' Mbit/s, all 20 | pilot fps | observer fps, median (own camera / following) | pilot Mbit/s |');
console.log('| --- | --- | --- | --- | --- |');
for (const cap of ['0', '24', '8']) {
  const server = await startServer(['--demo', '--poses', 'truth', '--port', '0', '--observer-mbit-s', cap]);
  const pilot = new Client(server.wsUrl);
  await pilot.open();
  pilot.send(hello('pilot', 'pilot', 'bench-pilot-token'));
  await pilot.waitText('welcome');
  pilot.send(view({ seq: 1, width: 1280, height: 720, quality: 80, max_fps: 30 }));
  const observers = await Promise.all(Array.from({ length: 20 }, () => connect(server.wsUrl)));
  observers.forEach((c, i) => c.send(i < 4
    ? view({ seq: 1, width: 1280, height: 720, quality: 80, max_fps: 15, yaw: 90 * i })
    : view({ seq: 1, mode: 'follow', session: 'pilot', max_fps: 15 })));
  await settle(2000);
  const frames0 = [pilot, ...observers].map((c) => c.frames.length);
  const bytes0 = [pilot, ...observers].map(bytes);
  const t0 = performance.now();
  await settle(6000);
  const s = (performance.now() - t0) / 1000;
  const fps = [pilot, ...observers].map((c, i) => (c.frames.length - frames0[i]) / s);
  const mbit = [pilot, ...observers].map((c, i) => ((bytes(c) - bytes0[i]) * 8) / 1e6 / s);
  const observerMbit = mbit.slice(1).reduce((a, b) => a + b, 0);
  console.log(`| ${cap === '0' ? 'no limit' : cap} | ${observerMbit.toFixed(1)} | ${fps[0].toFixed(1)} | ` +
    `${median(fps.slice(1, 5)).toFixed(1)} / ${median(fps.slice(5)).toFixed(1)} | ${mbit[0].toFixed(1)} |`);
  [pilot, ...observers].forEach((c) => c.close());
  await settle(500);
  await server.stop();
}
