// Soak (issue 22): a replayed dive (a fixed scene) with 16 client slots kept busy, each client
// joining, orbiting (a new view every 100 ms) and leaving after 5-20 s; the server's RSS sampled
// every 10 s must stay flat (within ±10 % of the first minute's), with no error message and no
// close the client did not ask for. Then the live demo on its own for a few minutes: its RSS per
// minute against its ground (tiles, triangles) and trajectory size, the growth that is expected.
//   node tests/bench/soak.mjs [--minutes 30] [--demo-minutes 5]
import fs from 'node:fs';
import path from 'node:path';
import { startServer } from '../lib/server.mjs';
import { Client, connect } from '../lib/client.mjs';
import { view } from '../../proto/js/protocol.js';

const arg = (name, fallback) => {
  const i = process.argv.indexOf(name);
  return i > 0 ? Number(process.argv[i + 1]) : fallback;
};
const minutes = arg('--minutes', 30), demoMinutes = arg('--demo-minutes', 5);
const settle = (ms) => new Promise((r) => setTimeout(r, ms));
const rssMb = (pid) => Number(fs.readFileSync(`/proc/${pid}/status`, 'utf8').match(/VmRSS:\s+(\d+)/)[1]) / 1024;
const OUT = process.env.EGOEXO_TEST_OUTPUT ?? '/tmp';

// A recording of the demo to replay (20 s of it).
const rec = path.join(OUT, 'soak-recording');
fs.rmSync(rec, { recursive: true, force: true });
const recorder = await startServer(['--demo', '--poses', 'truth', '--port', '0', '--record', rec]);
await settle(20000);
await recorder.stop();

// No observer camera cap: every client orbits on a camera of its own (the worst case for memory).
const server = await startServer(['--port', '0', '--replay', rec, '--observer-cameras', '0']);
const pid = server.proc.pid;
let errors = 0, unexpectedCloses = 0, sessions = 0, frames = 0;
const end = Date.now() + minutes * 60000;
async function churn(slot) {
  while (Date.now() < end) {
    let c;
    try {
      c = await connect(server.wsUrl);
    } catch {
      ++errors;
      await settle(1000);
      continue;
    }
    ++sessions;
    const stayMs = 5000 + ((slot * 7919 + sessions * 104729) % 15000);
    const leaveAt = Date.now() + stayMs;
    let seq = 0;
    while (Date.now() < leaveAt && Date.now() < end) {
      c.send(view({ seq: ++seq, width: 640, height: 480, yaw: (seq * 7 + slot * 22.5) % 360, pitch: 25 }));
      await settle(100);
    }
    errors += c.texts.filter((m) => m.type === 'error').length;
    frames += c.frames.length;
    if (c.closed) ++unexpectedCloses;
    c.close();
    await settle(200 + (slot % 5) * 100);
  }
}
const samples = [];
const sampler = setInterval(() => samples.push({ t_min: samples.length / 6, rss_mb: rssMb(pid) }), 10000);
await Promise.all(Array.from({ length: 16 }, (_, i) => churn(i)));
clearInterval(sampler);
await server.stop();
const base = samples.filter((s) => s.t_min <= 1).map((s) => s.rss_mb);
const baseMb = base.reduce((a, b) => a + b, 0) / Math.max(1, base.length);
const later = samples.filter((s) => s.t_min > 1).map((s) => s.rss_mb);
const lastMb = samples.at(-1)?.rss_mb ?? NaN;
console.log(`\n## Soak: replay, 16 client slots churning, ${minutes} min\n`);
console.log('| sessions | frames | errors | unexpected closes | RSS first minute | RSS last | RSS min / max after it | last / first |');
console.log('| --- | --- | --- | --- | --- | --- | --- | --- |');
console.log(`| ${sessions} | ${frames} | ${errors} | ${unexpectedCloses} | ${baseMb.toFixed(0)} MB | ${lastMb.toFixed(0)} MB | ${Math.min(...later).toFixed(0)} / ${Math.max(...later).toFixed(0)} MB | ${(lastMb / baseMb).toFixed(3)} |`);

// The demo's own growth.
const demo = await startServer(['--demo', '--poses', 'truth', '--port', '0']);
const watcher = await connect(demo.wsUrl);
console.log(`\n## The live demo alone, ${demoMinutes} min\n`);
console.log('| minute | RSS | ground tiles | ground triangles | trajectory points |');
console.log('| --- | --- | --- | --- | --- |');
let points = 0;
for (let m = 1; m <= demoMinutes; ++m) {
  await settle(60000);
  const scenes = watcher.texts.filter((t) => t.type === 'scene');
  for (const s of scenes) if (s.trajectory) points = s.trajectory.start + s.trajectory.points.length;
  const last = scenes.at(-1);
  console.log(`| ${m} | ${rssMb(demo.proc.pid).toFixed(0)} MB | ${last?.ground?.tiles ?? 0} | ${last?.ground?.triangles ?? 0} | ${points} |`);
  watcher.texts.length = 0;
}
watcher.close();
await demo.stop();
