// The EGL render backend in the real server (issue 10): a recorded dive replayed, paused at the
// same instants, by an Embree server and an EGL server (llvmpipe here); the orbit and trailing
// (EOB) views they send agree; a scene change between frames shows up in both; /metrics says
// which backend and device draw; an EGL platform that is missing falls back to Embree, saying
// why; a bad --renderer is refused. Real servers, real WebSocket clients, real JPEG decoding.
import test from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import { startServer, runServer, SIM_BIN as SIM } from '../lib/server.mjs';
import { connect, decodeJpeg } from '../lib/client.mjs';
import { recordInput } from '../lib/recording.mjs';

const OUT = process.env.EGOEXO_TEST_OUTPUT ?? '/tmp';
const PILOT_TOKEN = 'backends-test-pilot';
const dive = path.join(OUT, 'backends-dive');
const rec = path.join(OUT, 'backends-rec');
const recTrue = path.join(OUT, 'backends-rec-true');

const record = (out, extra) => recordInput(dive, out, extra);

test.before(async () => {
  process.env.EGOEXO_PILOT_TOKEN = PILOT_TOKEN;
  for (const d of [dive, rec, recTrue]) fs.rmSync(d, { recursive: true, force: true });
  execFileSync(SIM, ['--path', 'lawnmower', '--frames', '90', '--out', dive], { stdio: 'ignore' });
  // Our SLAM: a fused ground to orbit. The simulator's true trajectory: a metric scene, so that
  // the ROV has its real size in the trailing views.
  await record(rec, []);
  await record(recTrue, ['--poses', path.join(dive, 'groundtruth.txt')]);
});

const pilot = (url) => connect(url, 'pilot', PILOT_TOKEN);

async function rendererInfo(server) {
  const text = await (await fetch(server.url + 'metrics')).text();
  const m = text.match(/^egoexo_renderer_info\{backend="([^"]*)",device="([^"]*)"\} 1$/m);
  assert.ok(m, `no renderer info in /metrics:\n${text}`);
  return { backend: m[1], device: m[2] };
}

// The agreement test: PSNR over the image, and the mean absolute difference away from
// edges (pixels whose 3x3 neighbourhood in `a` spans more than 24 in a channel, grown by one).
function compare(a, b) {
  assert.equal(a.width, b.width);
  assert.equal(a.height, b.height);
  const w = a.width, h = a.height;
  const edge = new Uint8Array(w * h);
  for (let y = 0; y < h; ++y) {
    for (let x = 0; x < w; ++x) {
      for (let k = 0; k < 3 && !edge[y * w + x]; ++k) {
        let lo = 255, hi = 0;
        for (let dy = -1; dy <= 1; ++dy) {
          for (let dx = -1; dx <= 1; ++dx) {
            const xx = Math.min(w - 1, Math.max(0, x + dx)), yy = Math.min(h - 1, Math.max(0, y + dy));
            const v = a.data[(yy * w + xx) * 3 + k];
            lo = Math.min(lo, v);
            hi = Math.max(hi, v);
          }
        }
        if (hi - lo > 24) edge[y * w + x] = 1;
      }
    }
  }
  let se = 0, ad = 0, interior = 0;
  for (let y = 0; y < h; ++y) {
    for (let x = 0; x < w; ++x) {
      let nearEdge = false;
      for (let dy = -1; dy <= 1 && !nearEdge; ++dy) {
        for (let dx = -1; dx <= 1 && !nearEdge; ++dx) {
          nearEdge = edge[Math.min(h - 1, Math.max(0, y + dy)) * w + Math.min(w - 1, Math.max(0, x + dx))] === 1;
        }
      }
      for (let k = 0; k < 3; ++k) {
        const d = a.data[(y * w + x) * 3 + k] - b.data[(y * w + x) * 3 + k];
        se += d * d;
        if (!nearEdge) ad += Math.abs(d);
      }
      if (!nearEdge) ++interior;
    }
  }
  const mse = se / (w * h * 3);
  return { psnr: mse > 0 ? 10 * Math.log10(255 * 255 / mse) : 99, mad: interior ? ad / (interior * 3) : 0, interior: interior / (w * h) };
}

function assertAgree(a, b, what) {
  const c = compare(a, b);
  console.log(`${what}: PSNR ${c.psnr.toFixed(1)} dB, mean |diff| away from edges ${c.mad.toFixed(2)}/255 over ${(100 * c.interior).toFixed(0)} % of pixels`);
  assert.ok(c.psnr >= 35 || (c.mad <= 2 && c.interior > 0.5), `${what}: the backends differ: ${JSON.stringify(c)}`);
}

// Mean position of the pixels that differ by more than `threshold` (summed over channels).
function changedCentroid(a, b, threshold = 60) {
  let sx = 0, sy = 0, n = 0;
  for (let y = 0; y < a.height; ++y) {
    for (let x = 0; x < a.width; ++x) {
      const i = (y * a.width + x) * 3;
      const d = Math.abs(a.data[i] - b.data[i]) + Math.abs(a.data[i + 1] - b.data[i + 1]) + Math.abs(a.data[i + 2] - b.data[i + 2]);
      if (d > threshold) { sx += x; sy += y; ++n; }
    }
  }
  return n ? { x: sx / n, y: sy / n, n } : null;
}

async function seek(p, t) {
  p.send(JSON.stringify({ type: 'playback', action: 'seek', t }));
  return p.waitFor(() => p.texts.find((m) => m.type === 'scene' && m.playback && !m.playback.playing && Math.abs(m.playback.t_s - t) < 1e-6), `the seek to ${t}`, 15000);
}

const put = (name, img) => fs.writeFileSync(path.join(process.env.EGOEXO_TEST_IMAGES, `${name}.ppm`),
  Buffer.concat([Buffer.from(`P6 ${img.width} ${img.height} 255\n`), Buffer.from(img.data)]));

let nextSeq = 1;
async function frameOnce(p, view) {
  const seq = nextSeq++;
  p.send(JSON.stringify({ type: 'view', seq, quality: 95, ...view }));
  const f = await p.waitFrame(seq, 20000);
  return { bytes: Buffer.from(f.jpeg), quality: f.header.quality };
}

// A full-quality view of the settled scene. While a view changes the server sends it at a lower
// JPEG quality (the header says which), and after a seek the replay brings the path to that
// instant over a few updates: ask until two full-quality answers in a row are the same image.
async function frame(p, view) {
  let last = null;
  for (let i = 0; i < 30; ++i) {
    const next = await frameOnce(p, view);
    if (next.quality === 95 && last && next.bytes.equals(last)) return decodeJpeg(next.bytes);
    last = next.quality === 95 ? next.bytes : null;
    await new Promise((r) => setTimeout(r, 150));
  }
  assert.fail(`the ${view.mode} view did not settle`);
}

// A fixed orbit camera around a fixed target (the ROV moves under it).
const orbitAround = (target) => ({ mode: 'orbit', yaw: 30, pitch: 35, distance: 3, target, width: 640, height: 480, rov: true });

// The trailing view `f` frames back, opaque, and where the ROV is in it (opaque against nearly
// transparent: the pixels the model covers).
async function eobAt(p, f) {
  const opaque = await frame(p, { mode: 'eob', f, opacity: 1 });
  const faint = await frame(p, { mode: 'eob', f, opacity: 0.1 });
  return { image: opaque, rov: changedCentroid(opaque, faint) };
}

test('the Embree and EGL servers send the same orbit views of the fused ground, and both show scene changes', async () => {
  const embree = await startServer(['--port', '0', '--replay', rec, '--renderer', 'embree']);
  const egl = await startServer(['--port', '0', '--replay', rec, '--renderer', 'egl']);
  try {
    assert.equal((await rendererInfo(embree)).backend, 'embree');
    const info = await rendererInfo(egl);
    assert.equal(info.backend, 'egl', egl.stderr());
    assert.match(info.device, /EGL/);
    assert.match(egl.stderr(), /renderer: egl/);
    const frames = fs.readFileSync(path.join(rec, 'frames.csv'), 'utf8').trim().split('\n').length - 1;
    const pe = await pilot(embree.wsUrl), pg = await pilot(egl.wsUrl);
    for (const p of [pe, pg]) p.send(JSON.stringify({ type: 'playback', action: 'pause' }));
    const first = await pe.waitFor(() => pe.texts.find((m) => m.type === 'scene' && m.playback), 'a scene', 10000);
    const duration = first.playback.duration_s;
    assert.ok(frames > 60 && duration > 2, `${frames} frames over ${duration} s`);
    const tA = duration * 0.55, tB = duration * 0.95;
    const a = {}, b = {};
    const ORBIT = orbitAround((await seek(pe, tA)).rov_pose.position);
    for (const [name, p] of [['embree', pe], ['egl', pg]]) {
      await seek(p, tA);
      a[name] = { orbit: await frame(p, ORBIT) };
      await seek(p, tB);
      b[name] = { orbit: await frame(p, ORBIT) };
    }
    for (const [name, at] of [['t A', a], ['t B', b]]) assertAgree(at.embree.orbit, at.egl.orbit, `orbit at ${name}`);
    if (process.env.EGOEXO_TEST_IMAGES) {
      for (const be of ['embree', 'egl']) {
        put(`a-${be}-orbit`, a[be].orbit);
        put(`b-${be}-orbit`, b[be].orbit);
      }
    }
    // Between the two instants the ROV moved and the ground grew: both backends' images change,
    // in the same place.
    const ce = changedCentroid(a.embree.orbit, b.embree.orbit), cg = changedCentroid(a.egl.orbit, b.egl.orbit);
    assert.ok(ce && cg && ce.n > 500, `the orbit view changed: ${JSON.stringify({ ce, cg })}`);
    assert.ok(Math.hypot(ce.x - cg.x, ce.y - cg.y) < 5, `changes in the same place: ${JSON.stringify({ ce, cg })}`);
    assert.ok(Math.abs(ce.n - cg.n) < 0.1 * ce.n, `as many changed pixels: ${ce.n} vs ${cg.n}`);
    pe.close();
    pg.close();
  } finally {
    await embree.stop();
    await egl.stop();
  }
});

test('the Embree and EGL servers draw the ROV into the same past frames (EOB)', async () => {
  const embree = await startServer(['--port', '0', '--replay', recTrue, '--renderer', 'embree']);
  const egl = await startServer(['--port', '0', '--replay', recTrue, '--renderer', 'egl']);
  try {
    const pe = await pilot(embree.wsUrl), pg = await pilot(egl.wsUrl);
    for (const p of [pe, pg]) p.send(JSON.stringify({ type: 'playback', action: 'pause' }));
    const first = await pe.waitFor(() => pe.texts.find((m) => m.type === 'scene' && m.playback), 'a scene', 10000);
    const t = first.playback.duration_s * 0.9;
    await seek(pe, t);
    await seek(pg, t);
    // The EOB view from a reference frame far enough back that the whole ROV is in it (closer,
    // the past camera sits inside the model).
    let best = null;
    const pixels = 640 * 480;
    for (const f of [20, 30, 45, 60, 75]) {
      const e = await eobAt(pe, f);
      if (e.rov && e.rov.n < 0.3 * pixels && (!best || e.rov.n > best.embree.rov.n)) best = { f, embree: e };
    }
    assert.ok(best && best.embree.rov.n > 300, `the ROV is in some EOB view: ${JSON.stringify(best?.embree.rov)}`);
    best.egl = await eobAt(pg, best.f);
    if (process.env.EGOEXO_TEST_IMAGES) {
      for (const be of ['embree', 'egl']) put(`${be}-eob`, best[be].image);
    }
    console.log(`EOB f=${best.f}: the ROV over ${best.embree.rov.n} px (Embree) and ${best.egl.rov?.n} px (EGL)`);
    assertAgree(best.embree.image, best.egl.image, `EOB f=${best.f}`);
    assert.ok(best.egl.rov && Math.hypot(best.egl.rov.x - best.embree.rov.x, best.egl.rov.y - best.embree.rov.y) < 3,
      `the ROV in the same place: ${JSON.stringify({ embree: best.embree.rov, egl: best.egl.rov })}`);
    assert.ok(Math.abs(best.egl.rov.n - best.embree.rov.n) < 0.05 * best.embree.rov.n, 'as many ROV pixels');
    pe.close();
    pg.close();
  } finally {
    await embree.stop();
    await egl.stop();
  }
});

test('an EGL platform that is not there falls back to Embree, saying why, and serves', async () => {
  const server = await startServer(['--port', '0', '--replay', rec, '--renderer', 'egl', '--egl-platform', 'device']);
  try {
    const info = await rendererInfo(server);
    if (info.backend === 'egl') {
      // A machine with a GPU's EGL device: it must be that device, not llvmpipe.
      assert.doesNotMatch(info.device, /llvmpipe/);
    } else {
      assert.equal(info.backend, 'embree');
      assert.match(server.stderr(), /the EGL backend cannot start \(no headless EGL display \(platform device\)/);
    }
    const p = await pilot(server.wsUrl);
    p.send(JSON.stringify({ type: 'view', seq: 1, mode: 'orbit', width: 160, height: 120 }));
    assert.equal(decodeJpeg((await p.waitFrame(1, 20000)).jpeg).width, 160);
    p.close();
  } finally {
    await server.stop();
  }
});

test('a bad renderer name or EGL platform is refused at start with the choices', async () => {
  const r1 = await runServer(['--port', '0', '--renderer', 'vulkan']);
  assert.notEqual(r1.code, 0);
  assert.match(r1.stderr, /--renderer must be embree or egl, got 'vulkan'/);
  const r2 = await runServer(['--port', '0', '--renderer', 'egl', '--egl-platform', 'x11']);
  assert.notEqual(r2.code, 0);
  assert.match(r2.stderr, /EGL platform must be auto, device or surfaceless, got 'x11'/);
});
