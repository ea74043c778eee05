// Orbit clients that keep moving their views (issue 24: dynamic resolution), on the demo with
// its SLAM live on the camera: N clients, each its own camera, turning 30°/s with a new view every
// 33 ms and asking 30 fps, at 640x480 and 1280x720, with --interactive-scale off (every frame at
// full resolution) and auto (moving views drawn with fewer pixels while the render thread is
// behind). For each: the delivered fps (median, min), the mean scale of the frames' width,
// view → frame p50 / p95 (a view's send to the first frame answering it), and, after the views
// stop, the time until each client has its full-resolution still frame (the slowest). 4 s of
// moving after 1.5 s to settle; same machine, same run.
//   node tests/bench/moving.mjs        (prints markdown table rows)
import { startServer } from '../lib/server.mjs';
import { connect } from '../lib/client.mjs';
import { view, FRAME_FLAG_REDUCED } from '../../proto/js/protocol.js';

const settle = (ms) => new Promise((r) => setTimeout(r, ms));
const pct = (xs, p) => { const s = [...xs].sort((a, b) => a - b); return s[Math.min(s.length - 1, Math.floor(p * s.length))] ?? NaN; };

console.log('| --interactive-scale | clients x size | fps, median / min | mean scale | view → frame p50 / p95, ms | full resolution after stopping, ms | renders abandoned (replaced views) |');
console.log('| --- | --- | --- | --- | --- | --- | --- |');
for (const mode of ['off', 'auto']) {
  for (const [w, h] of [[640, 480], [1280, 720]]) {
    for (const n of [1, 4]) {
      // Observers alone (no render share applies), no camera, size, rate or bandwidth caps: the
      // render thread is what is measured.
      const server = await startServer(['--demo', '--port', '0', '--observer-cameras', '0', '--observer-size', '1920x1080',
        '--observer-fps', '60', '--observer-mbit-s', '0', '--interactive-scale', mode]);
      const clients = await Promise.all(Array.from({ length: n }, () => connect(server.wsUrl)));
      const sent = clients.map(() => new Map());
      let seq = 0;
      const send = (i, yaw) => {
        ++seq;
        sent[i].set(seq, performance.now());
        clients[i].send(view({ seq, yaw, pitch: 25, distance: 3, width: w, height: h, quality: 80, max_fps: 30 }));
        return seq;
      };
      const t0 = performance.now();
      const timer = setInterval(() => clients.forEach((_, i) => send(i, 90 * i + 30 * (performance.now() - t0) / 1000)), 33);
      await settle(1500);
      const from = clients.map((c) => c.frames.length);
      const start = performance.now();
      await settle(4000);
      clearInterval(timer);
      const seconds = (performance.now() - start) / 1000;
      const fps = clients.map((c, i) => (c.frames.length - from[i]) / seconds);
      const latencies = [], scales = [];
      clients.forEach((c, i) => {
        const seen = new Set();
        for (const f of c.frames.slice(from[i])) {
          scales.push(f.header.width / w);
          if (!seen.has(f.header.seq) && sent[i].has(f.header.seq)) {
            seen.add(f.header.seq);
            latencies.push(f.receivedAt - sent[i].get(f.header.seq));
          }
        }
      });
      // Stop: one last view each; how long until its full-resolution frame arrives.
      const last = clients.map((_, i) => send(i, 90 * i + 30 * (performance.now() - t0) / 1000));
      const stopAt = performance.now();
      const full = await Promise.all(clients.map((c, i) => c.waitFor(() => c.frames.find((f) => f.header.seq === last[i] &&
        (f.header.flags & FRAME_FLAG_REDUCED) === 0 && f.header.width === w), 'the full-resolution still frame', 5000)
        .then((f) => f.receivedAt - stopAt).catch(() => NaN)));
      const metrics = await (await fetch(new URL('/metrics', server.url))).text();
      const cancelled = Number(metrics.match(/^egoexo_render_cancelled_total (\S+)/m)?.[1] ?? NaN);
      console.log(`| ${mode} | ${n} x ${w}x${h} | ${pct(fps, 0.5).toFixed(1)} / ${Math.min(...fps).toFixed(1)} | ` +
        `${(scales.reduce((a, b) => a + b, 0) / Math.max(1, scales.length)).toFixed(2)} | ${pct(latencies, 0.5).toFixed(0)} / ${pct(latencies, 0.95).toFixed(0)} | ` +
        `${Math.max(...full).toFixed(0)} | ${cancelled} |`);
      clients.forEach((c) => c.close());
      await server.stop();
    }
  }
}
