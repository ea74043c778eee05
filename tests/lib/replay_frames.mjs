// The frames a replay serves at fixed dive times, to compare two replays byte for byte (a
// refactoring must not change them, issue 20; an MCAP replays as its folder does, issue 25).
// For each of several dive times it pauses, seeks, and asks for the camera view, a trailing view
// (f = 20) and two orbit views; resolves to [{t, view, jpeg}].
import { spawn } from 'node:child_process';
import { connect } from './client.mjs';

const TOKEN = 'compare-replay-frames';

function start(bin, replay) {
  return new Promise((resolve, reject) => {
    const proc = spawn(bin, ['--replay', replay, '--port', '0'], {
      stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, EGOEXO_PILOT_TOKEN: TOKEN },
    });
    let out = '', err = '';
    proc.stderr.on('data', (d) => { err += d; });
    proc.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/http:\/\/([\d.]+|localhost):(\d+)\//);
      if (m) resolve({ proc, url: `ws://127.0.0.1:${m[2]}/ws` });
    });
    proc.on('exit', (code) => reject(new Error(`${bin} --replay ${replay} exited with ${code}: ${err}`)));
    setTimeout(() => reject(new Error(`${bin} did not start`)), 30000);
  });
}

export async function replayViews(bin, replay) {
  const server = await start(bin, replay);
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

// Compares two lists from replayViews: one line per frame; resolves to the number that differ.
export function compareViews(a, b, log = console.log) {
  let differ = 0;
  a.forEach((fa, i) => {
    const same = b[i] && fa.jpeg.equals(b[i].jpeg);
    if (!same) differ += 1;
    log(`t=${fa.t.toFixed(2)} s ${fa.view}: ${fa.jpeg.length} / ${b[i]?.jpeg.length} bytes, ${same ? 'identical' : 'DIFFERENT'}`);
  });
  return differ + Math.abs(a.length - b.length);
}
