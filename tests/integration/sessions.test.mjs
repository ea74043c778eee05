// Many clients on one dive (issue 7): roles and tokens, follow mode with shared renders,
// /metrics, and a client that stops reading. Real server, real WebSocket clients on loopback.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { startServer } from '../lib/server.mjs';
import { Client, connect, decodeJpeg } from '../lib/client.mjs';
import { view, hello, playback, pushView } from '../../proto/js/protocol.js';

const PILOT_TOKEN = 'test-pilot-token';
const TRAINER_TOKEN = 'test-trainer-token';
let server;
before(async () => {
  process.env.EGOEXO_PILOT_TOKEN = PILOT_TOKEN;
  process.env.EGOEXO_TRAINER_TOKEN = TRAINER_TOKEN;
  // No observer camera cap (--observer-cameras 0): these tests are of the sessions' machinery
  // with many distinct cameras; the cap itself is tested in security.test.mjs.
  server = await startServer(['--demo', '--poses', 'truth', '--port', '0', '--observer-cameras', '0']);
});
after(async () => { await server?.stop(); });

async function metrics() {
  const text = await (await fetch(server.url + 'metrics')).text();
  const values = {};
  for (const line of text.split('\n')) {
    const m = line.match(/^([a-z_]+)(\{[^}]*\})? ([-0-9.e+]+)$/);
    if (m) values[m[1]] = Number(m[3]);
  }
  return values;
}

async function pilot() {
  const c = new Client(server.wsUrl);
  await c.open();
  c.send(hello('pilot', 'pilot', PILOT_TOKEN));
  await c.waitText('welcome');
  return c;
}

test('pilot and trainer need their token; observers may not control playback', async () => {
  const c = new Client(server.wsUrl);
  await c.open();
  c.send(hello('pilot', 'impostor', 'wrong'));
  const err = await c.waitText('error');
  assert.equal(err.code, 'forbidden');
  assert.equal(c.texts.some((m) => m.type === 'welcome'), false);
  c.send(hello('pilot', 'pilot', PILOT_TOKEN));
  const welcome = await c.waitText('welcome');
  assert.equal(welcome.role, 'pilot');
  c.send(playback('pause'));
  assert.equal((await c.waitText('error', { after: c.texts.length })).code, 'unsupported');
  c.close();

  const o = await connect(server.wsUrl);  // observers need no token
  o.send(playback('seek', { t: 10 }));
  assert.equal((await o.waitText('error')).code, 'not_allowed');
  o.send(view({ seq: 1, width: 64, height: 48 }));
  await o.waitFrame(1);  // and stays connected
  o.close();
});

test('pilots and trainers are told who is connected and what each views; observers are not', async () => {
  const pilot = new Client(server.wsUrl);
  await pilot.open();
  pilot.send(hello('pilot', 'the pilot', PILOT_TOKEN));
  const me = (await pilot.waitText('welcome')).session;
  pilot.send(view({ seq: 1, width: 64, height: 48 }));
  const a = new Client(server.wsUrl);
  await a.open();
  a.send(hello('observer', 'student\nforged'));
  const aId = (await a.waitText('welcome')).session;
  a.send(view({ seq: 1, mode: 'follow', session: 'pilot' }));
  const b = new Client(server.wsUrl);
  await b.open();
  b.send(hello('observer', 'camera watcher'));
  const bId = (await b.waitText('welcome')).session;
  b.send(view({ seq: 1, mode: 'ego' }));
  const list = await pilot.waitFor(() => {
    const m = pilot.texts.filter((t) => t.type === 'clients').at(-1);
    return m && m.clients.length >= 3 && m.clients.find((c) => c.session === bId)?.mode === 'ego' ? m : null;
  }, 'a clients list with all three', 10000);
  const byId = Object.fromEntries(list.clients.map((c) => [c.session, c]));
  assert.deepEqual(byId[me], { session: me, name: 'the pilot', role: 'pilot', mode: 'orbit' });
  assert.deepEqual(byId[aId], { session: aId, name: 'student?forged', role: 'observer', mode: 'follow', follows: 'pilot' });
  assert.deepEqual(byId[bId], { session: bId, name: 'camera watcher', role: 'observer', mode: 'ego' });
  // One leaves: the list says so. Observers never get one.
  b.close();
  await pilot.waitFor(() => {
    const m = pilot.texts.filter((t) => t.type === 'clients').at(-1);
    return m && !m.clients.some((c) => c.session === bId);
  }, 'the list without the one who left', 10000);
  assert.equal(a.texts.some((t) => t.type === 'clients'), false);
  pilot.close();
  a.close();
  await new Promise((r) => setTimeout(r, 300));
});

test('a trainer brings every observer to its view, locks them to it and releases them', async () => {
  const trainer = new Client(server.wsUrl);
  await trainer.open();
  trainer.send(hello('trainer', 'teacher', TRAINER_TOKEN));
  const tId = (await trainer.waitText('welcome')).session;
  trainer.send(pushView());  // no view yet: nothing to bring them to
  assert.equal((await trainer.waitText('error')).code, 'bad_state');
  trainer.send(view({ seq: 1, yaw: 123, pitch: 33, distance: 4.5, width: 64, height: 48 }));
  await trainer.waitFrame(1, 10000);
  const students = await Promise.all(Array.from({ length: 5 }, () => connect(server.wsUrl)));
  students[0].send(pushView());
  assert.equal((await students[0].waitText('error')).code, 'not_allowed');  // observers may not
  trainer.send(pushView());
  for (const s of students) {
    const m = await s.waitText('pushed_view');
    assert.deepEqual([m.from, m.name, m.lock, m.view.mode, m.view.yaw, m.view.pitch, m.view.distance], [tId, 'teacher', false, 'orbit', 123, 33, 4.5]);
  }
  // Locked: only following the trainer; another view is refused, and a late student is locked too.
  trainer.send(pushView({ lock: true }));
  for (const s of students) await s.waitFor(() => s.texts.some((m) => m.type === 'pushed_view' && m.lock), 'the lock', 5000);
  const before = students[1].texts.length;
  students[1].send(view({ seq: 2, yaw: 10, width: 64, height: 48 }));
  const refused = await students[1].waitText('error', { after: before });
  assert.equal(refused.code, 'not_allowed');
  assert.match(refused.message, /locked observers to their view/);
  students[1].send(view({ seq: 3, mode: 'follow', session: tId }));
  trainer.send(view({ seq: 4, yaw: 124, width: 64, height: 48 }));
  await students[1].waitFrame(3, 10000);  // the trainer's frames
  const late = await connect(server.wsUrl);
  await late.waitFor(() => late.texts.some((m) => m.type === 'pushed_view' && m.lock && m.from === tId), 'the lock for a late student', 5000);
  // Released: views of their own again. The trainer leaving releases too.
  trainer.send(pushView({ release: true }));
  for (const s of [...students, late]) await s.waitFor(() => s.texts.some((m) => m.type === 'pushed_view' && m.released), 'the release', 5000);
  students[2].send(view({ seq: 5, yaw: 50, width: 64, height: 48 }));
  await students[2].waitFrame(5, 10000);
  trainer.send(pushView({ lock: true }));
  await late.waitFor(() => late.texts.filter((m) => m.type === 'pushed_view' && m.lock).length >= 2, 'locked again', 5000);
  trainer.close();
  await late.waitFor(() => late.texts.filter((m) => m.type === 'pushed_view' && m.released).length >= 2, 'released when the trainer left', 5000);
  for (const s of [...students, late]) s.close();
  await new Promise((r) => setTimeout(r, 300));
});

test('20 clients with different views all get frames of the size they asked for', async () => {
  const clients = await Promise.all(Array.from({ length: 20 }, () => connect(server.wsUrl)));
  clients.forEach((c, i) => c.send(view({ seq: 1, yaw: i * 18, width: 80 + 8 * i, height: 60 + 4 * i })));
  await Promise.all(clients.map((c) => c.waitFrame(1, 30000)));
  clients.forEach((c, i) => {
    const img = decodeJpeg(c.frames.find((f) => f.header.seq === 1).jpeg);
    assert.deepEqual([img.width, img.height], [80 + 8 * i, 60 + 4 * i]);
  });
  clients.forEach((c) => c.close());
});

test('10 followers of the pilot get the pilot\'s frames, rendered once', async () => {
  const p = await pilot();
  p.send(view({ seq: 1, yaw: 100, width: 320, height: 240, max_fps: 15 }));
  await p.waitFrame(1);
  const followers = await Promise.all(Array.from({ length: 10 }, () => connect(server.wsUrl)));
  followers.forEach((f, i) => f.send(view({ seq: 100 + i, mode: 'follow', session: 'pilot' })));
  await Promise.all(followers.map((f, i) => f.waitFrame(100 + i, 20000)));
  const m0 = await metrics();
  const pilotFrames0 = p.frames.length;
  await new Promise((r) => setTimeout(r, 3000));
  const m1 = await metrics();
  const pilotFrames = p.frames.length - pilotFrames0;
  const renders = m1.egoexo_renders_total - m0.egoexo_renders_total;
  assert.ok(pilotFrames >= 10, `the pilot got only ${pilotFrames} frames in 3 s`);
  // One render per pilot frame (a follower never adds one); allow the edges of the window.
  assert.ok(renders <= pilotFrames + 2, `${renders} renders for ${pilotFrames} pilot frames`);
  // The followers' frames are byte for byte the pilot's (same scene version, same picture).
  const last = p.frames.at(-1);
  for (const f of followers) {
    await f.waitFor(() => f.frames.some((x) => x.header.sceneVersion >= last.header.sceneVersion), 'a recent frame', 20000);
    const same = f.frames.find((x) => x.header.sceneVersion === last.header.sceneVersion);
    if (same) assert.deepEqual(Buffer.from(same.jpeg), Buffer.from(last.jpeg));
    assert.ok(f.frames.every((x) => x.header.width === 320));
  }
  // Following nobody is an error, not a hang.
  const lost = await connect(server.wsUrl);
  lost.send(view({ seq: 1, mode: 'follow', session: '999999' }));
  assert.equal((await lost.waitText('error')).code, 'not_found');
  [p, lost, ...followers].forEach((c) => c.close());
});

test('while the camera moves frames come at the interactive quality, then a full-quality still', async () => {
  const c = await connect(server.wsUrl);
  // Target a fixed point: frames then change only with the view, not with the moving ROV.
  const scene = await c.waitText('scene');
  const target = scene.rov_pose.position;
  for (let i = 1; i <= 15; ++i) {
    c.send(view({ seq: i, yaw: 10 * i, target, width: 320, height: 240, quality: 90 }));
    await new Promise((r) => setTimeout(r, 30));
  }
  await c.waitFrame(15, 20000);
  const during = c.frames.filter((f) => f.header.seq < 15);
  assert.ok(during.length > 0 && during.every((f) => f.header.quality <= 50),
    `qualities while moving: ${during.map((f) => f.header.quality).join(',')}`);
  // Then, still: one more frame of the last view at the quality asked for.
  const still = await c.waitFor(() => c.frames.find((f) => f.header.seq === 15 && f.header.quality === 90),
    'the full-quality still', 20000);
  assert.ok(still.jpeg.length > during.at(-1).jpeg.length, 'the still is the larger JPEG');
  c.close();
});

test('a client that stops reading is closed, and the others keep their frame rate', async () => {
  const watcher = await connect(server.wsUrl);
  watcher.send(view({ seq: 1, width: 320, height: 240, max_fps: 20 }));
  await watcher.waitFrame(1);
  const rate = async (ms) => {
    const n = watcher.frames.length;
    await new Promise((r) => setTimeout(r, ms));
    return (watcher.frames.length - n) / (ms / 1000);
  };
  const alone = await rate(3000);
  const m0 = await metrics();
  // The slow client asks for large frames (so that socket buffers fill in seconds, not minutes),
  // then never reads its socket again.
  const slow = await connect(server.wsUrl);
  slow.send(view({ seq: 1, width: 960, height: 720, quality: 95, max_fps: 30 }));
  slow.ws._socket.pause();
  const whileFilling = await rate(4000);
  // The server counts the client it closes (the client, not reading, cannot see the close yet).
  const deadline = Date.now() + 60000;
  let m1 = await metrics();
  while (m1.egoexo_clients_dropped_slow_total === m0.egoexo_clients_dropped_slow_total && Date.now() < deadline) {
    await new Promise((r) => setTimeout(r, 500));
    m1 = await metrics();
  }
  assert.ok(m1.egoexo_clients_dropped_slow_total > m0.egoexo_clients_dropped_slow_total,
    'the server closed the client that stopped reading');
  slow.ws._socket.resume();  // now it reads: the close arrives after what was queued
  await slow.waitFor(() => slow.closed, 'the close to reach the slow client', 30000);
  const after = await rate(3000);
  console.log(`watcher: ${alone.toFixed(1)} fps alone, ${whileFilling.toFixed(1)} fps while the ` +
              `stalled client's buffers filled, ${after.toFixed(1)} fps after it was closed`);
  // Until its socket buffers are full a client that stopped reading looks like one that reads,
  // and its renders take their share of the two cores; after that it costs nothing. The test
  // asserts that the watcher is never starved and recovers; the numbers are in the docs.
  assert.ok(whileFilling >= 0.7 * alone, `watcher starved: ${alone.toFixed(1)} -> ${whileFilling.toFixed(1)} fps`);
  assert.ok(after >= 0.8 * alone, `watcher did not recover: ${alone.toFixed(1)} -> ${after.toFixed(1)} fps`);
  watcher.close();
});

test('a flood of messages closes only the flooder; a burst of views just takes the latest', async () => {
  const watcher = await connect(server.wsUrl);
  watcher.send(view({ seq: 1, width: 160, height: 120 }));
  await watcher.waitFrame(1);
  // A burst of 300 views (within the burst allowance): answered by a frame for the last one.
  const burst = await connect(server.wsUrl);
  for (let i = 1; i <= 300; ++i) burst.send(view({ seq: i, yaw: i, width: 160, height: 120 }));
  await burst.waitFrame(300, 20000);
  assert.equal(burst.closed, null);
  // A flood of 5000 messages: closed as a policy violation.
  const flooder = await connect(server.wsUrl);
  for (let i = 0; i < 5000; ++i) flooder.send('{"type":"ping"}');
  await flooder.waitFor(() => flooder.closed, 'the flooder to be closed', 20000);
  // 1008 (policy violation) when the close frame gets through; 1006 when the flooder's own
  // unread messages make the kernel reset the connection first.
  assert.ok([1006, 1008].includes(flooder.closed.code), `close code ${flooder.closed.code}`);
  // Nobody else noticed.
  const n = watcher.frames.length;
  await watcher.waitFor(() => watcher.frames.length > n + 3, 'the watcher\'s frames', 20000);
  assert.equal(watcher.closed, null);
  [watcher, burst].forEach((c) => c.close());
});

test('the pilot\'s rate holds while 6 observers orbit at 1280x720: their views give way, not the pilot\'s rate', async () => {
  const p = await pilot();
  p.send(view({ seq: 1, width: 640, height: 480, quality: 80, max_fps: 30 }));
  await p.waitFrame(1, 10000);
  const rate = async (c, ms) => {
    const n = c.frames.length;
    await new Promise((r) => setTimeout(r, ms));
    return (c.frames.length - n) / (ms / 1000);
  };
  const alone = await rate(p, 3000);
  // Six observers, each turning its own 1280x720 camera with a new view every 33 ms.
  const observers = await Promise.all(Array.from({ length: 6 }, () => connect(server.wsUrl)));
  let seq = 1;
  const t0 = performance.now();
  const timer = setInterval(() => observers.forEach((o, i) => o.send(view({ seq: ++seq, yaw: 60 * i + (performance.now() - t0) / 30,
    width: 1280, height: 720, quality: 80, max_fps: 30 }))), 33);
  try {
    await new Promise((r) => setTimeout(r, 1500));
    const loaded = await rate(p, 4000);
    const observerFrames = observers.reduce((n, o) => n + o.frames.length, 0);
    const reduced = observers.reduce((n, o) => n + o.frames.filter((f) => f.header.flags & 4).length, 0);
    console.log(`pilot ${alone.toFixed(1)} fps alone, ${loaded.toFixed(1)} with 6 moving observers ` +
      `(${observerFrames} observer frames, ${reduced} at reduced resolution)`);
    assert.ok(observers.every((o) => o.frames.length > 0), 'every observer got frames');
    assert.ok(loaded >= 0.75 * alone, `the pilot fell from ${alone.toFixed(1)} to ${loaded.toFixed(1)} fps`);
    assert.ok(p.frames.slice(-20).every((f) => (f.header.flags & 4) === 0 && f.header.width === 640), 'the pilot\'s still view stays full size');
  } finally {
    clearInterval(timer);
    observers.forEach((o) => o.close());
    p.close();
  }
});

test('after all of that, no session is left behind', async () => {
  // Every client above closed (or was closed): the server's count returns to zero.
  const deadline = Date.now() + 20000;
  let m = await metrics();
  while (m.egoexo_clients !== 0 && Date.now() < deadline) {
    await new Promise((r) => setTimeout(r, 250));
    m = await metrics();
  }
  assert.equal(m.egoexo_clients, 0);
  const health = await (await fetch(server.url + 'healthz')).json();
  assert.equal(health.clients, 0);
});
