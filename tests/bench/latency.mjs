// View-to-frame latency on loopback: one client (the pilot: observers are capped at 15 fps, which
// would measure the cap) changes its orbit camera N times, waiting for the frame answering each
// view; prints p50/p95/max and the frame rate of an idle stream.
//   node tests/bench/latency.mjs [--views 100] [--width 640] [--height 480]
import { startServer } from '../lib/server.mjs';
import { connect } from '../lib/client.mjs';
import { view } from '../../proto/js/protocol.js';

const arg = (name, def) => {
  const i = process.argv.indexOf(`--${name}`);
  return i > 0 ? Number(process.argv[i + 1]) : def;
};
const views = arg('views', 100);
const width = arg('width', 640);
const height = arg('height', 480);

process.env.EGOEXO_PILOT_TOKEN = 'bench-pilot-token';
const server = await startServer();
const c = await connect(server.wsUrl, 'pilot', 'bench-pilot-token');
await c.waitText('scene');
const latencies = [];
const renderMs = [];
for (let seq = 1; seq <= views; ++seq) {
  const t0 = performance.now();
  c.send(view({ seq, yaw: (seq * 7) % 360, width, height, quality: 80 }));
  const f = await c.waitFrame(seq);
  latencies.push(performance.now() - t0);
  renderMs.push(f.header.renderMs + f.header.encodeMs);
}
const pct = (xs, p) => [...xs].sort((a, b) => a - b)[Math.min(xs.length - 1, Math.floor(p * xs.length))];
// Idle stream: the camera follows the moving ROV; count frames over 3 s.
const n0 = c.frames.length;
await new Promise((r) => setTimeout(r, 3000));
const fps = (c.frames.length - n0) / 3;
console.log(`| ${width}x${height} | ${views} | ${pct(latencies, 0.5).toFixed(1)} | ${pct(latencies, 0.95).toFixed(1)} | ` +
  `${Math.max(...latencies).toFixed(1)} | ${pct(renderMs, 0.5).toFixed(1)} | ${fps.toFixed(1)} |`);
c.close();
await server.stop();
