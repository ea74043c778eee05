// Compares the frames two egoexo-server binaries serve for the same recorded dive, byte for
// byte: a refactoring of the server must not change what a replay shows (issue 20).
//   node scripts/compare_replay_frames.mjs OLD_SERVER NEW_SERVER RECORDING_DIR
// For each of several dive times it pauses, seeks, and asks for the camera view, a trailing
// view (f = 20) and two orbit views; it prints one line per frame and exits 1 on a difference.
import { spawn } from 'node:child_process';
import { connect } from '../tests/lib/client.mjs';

const [oldBin, newBin, rec] = process.argv.slice(2);
if (!rec) {
  console.error('usage: node scripts/compare_replay_frames.mjs OLD_SERVER NEW_SERVER RECORDING_DIR');
  process.exit(2);
}
const TOKEN = 'compare-replay';

function start(bin) {
  return new Promise((resolve, reject) => {
    const proc = spawn(bin, ['--replay', rec, '--port', '0'], {
      stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, EGOEXO_PILOT_TOKEN: TOKEN },
    });
    let out = '';
    proc.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/http:\/\/([\d.]+|localhost):(\d+)\//);
      if (m) resolve({ proc, url: `ws://127.0.0.1:${m[2]}/ws` });
    });
    proc.on('exit', (code) => reject(new Error(`${bin} exited with ${code}`)));
    setTimeout(() => reject(new Error(`${bin} did not start`)), 30000);
  });
}

async function framesOf(bin) {
  const server = await start(bin);
  const out = [];
  try {
    const c = await connect(server.url, 'pilot', TOKEN);
    const first = await c.waitText('scene', { timeoutMs: 10000 });
    const duration = first.playback.duration_s;
    c.send(JSON.stringify({ type: 'playback', action: 'pause' }));
    let seq = 0;
    for (const fraction of [0.1, 0.5, 0.9]) {
      const t = fraction * duration;
      c.send(JSON.stringify({ type: 'playback', action: 'seek', t }));
      await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.playback && !m.playback.playing &&
        Math.abs(m.playback.t_s - t) < 1e-6), 'the seek', 10000);
      await new Promise((r) => setTimeout(r, 300));  // the seeked scene reaches the renderer
      for (const v of [{ mode: 'ego' }, { mode: 'eob', f: 20 },
        { mode: 'orbit', width: 320, height: 240, quality: 90 },
        { mode: 'orbit', yaw: 120, pitch: 40, distance: 4, width: 400, height: 300, quality: 90 }]) {
        seq += 1;
        c.send(JSON.stringify({ type: 'view', seq, ...v }));
        // The full-quality still of this view (a moving view may first get a lighter frame).
        await new Promise((r) => setTimeout(r, 700));
        const frame = c.frames.filter((f) => f.header.seq === seq).at(-1);
        if (!frame) throw new Error(`${bin}: no frame for view ${seq}`);
        out.push({ t, view: JSON.stringify(v), jpeg: Buffer.from(frame.jpeg) });
      }
    }
    c.close();
  } finally {
    server.proc.kill('SIGTERM');
  }
  return out;
}

const a = await framesOf(oldBin);
const b = await framesOf(newBin);
let differ = 0;
a.forEach((fa, i) => {
  const same = fa.jpeg.equals(b[i].jpeg);
  if (!same) differ += 1;
  console.log(`t=${fa.t.toFixed(2)} s ${fa.view}: ${fa.jpeg.length} / ${b[i].jpeg.length} bytes, ${same ? 'identical' : 'DIFFERENT'}`);
});
console.log(`${a.length - differ} passed, ${differ} failed`);
process.exit(differ ? 1 : 0);
