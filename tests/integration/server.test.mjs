// The real egoexo-server process, a real WebSocket client on loopback, real JPEG decoding.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import net from 'node:net';
import { startServer, runServer } from '../lib/server.mjs';
import { Client, connect, decodeJpeg, meanAbsDiff } from '../lib/client.mjs';
import { view } from '../../proto/js/protocol.js';

let server;
// The views' geometry is checked against the truth: the demo draws from its true poses here
// (tests/integration/slam.test.mjs runs the default, SLAM-posed demo).
before(async () => { server = await startServer(['--demo', '--port', '0', '--poses', 'truth']); });
after(async () => { await server?.stop(); });

test('serves the page and /healthz over HTTP', async () => {
  const page = await fetch(server.url);
  assert.equal(page.status, 200);
  assert.match(await page.text(), /<html|<!doctype html/i);
  const health = await (await fetch(server.url + 'healthz')).json();
  assert.equal(health.status, 'ok');
  const proto = await fetch(server.url + 'proto/protocol.js');
  assert.equal(proto.status, 200);
  assert.match(proto.headers.get('content-type'), /javascript/);
});

test('hello gets a welcome with a session id', async () => {
  const c = new Client(server.wsUrl);
  await c.open();
  c.send(JSON.stringify({ type: 'hello', role: 'observer', name: 'it' }));
  const welcome = await c.waitText('welcome');
  assert.match(welcome.session, /^\d+$/);
  assert.equal(welcome.role, 'observer');
  assert.ok(welcome.limits.max_width >= 1280);
  c.close();
});

test('scene messages carry altitude, tracking state and the trajectory as deltas', async () => {
  const c = await connect(server.wsUrl);
  await c.waitFor(() => c.texts.filter((m) => m.type === 'scene' && m.trajectory).length >= 3,
    'three scene messages with trajectory points', 20000);
  const scenes = c.texts.filter((m) => m.type === 'scene');
  const first = scenes[0];
  assert.equal(first.tracking_state, 'ground_truth');
  assert.ok(first.altitude_m > 0.5 && first.altitude_m < 3, `altitude ${first.altitude_m}`);
  assert.equal(first.trajectory.start, 0);
  // Each later message continues where the client's copy ends.
  let have = 0;
  for (const m of scenes.filter((x) => x.trajectory)) {
    assert.equal(m.trajectory.start, have);
    have += m.trajectory.points.length;
  }
  assert.ok(have >= 1);
  // Per-stage rates, once a second of history exists.
  const withStats = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.stats &&
      'camera_frames_per_s' in m.stats), 'scene stats', 20000);
  assert.ok(withStats.stats.camera_frames_per_s > 5, JSON.stringify(withStats.stats));
  assert.ok('renders_per_s' in withStats.stats && 'frames_sent_per_s' in withStats.stats);
  c.close();
});

test('two views with different yaw give two different JPEGs of the asked size, ROV in the middle', async () => {
  const c = await connect(server.wsUrl);
  const scene = await c.waitText('scene');
  assert.equal(scene.rov_pose.position.length, 3);
  const base = { width: 640, height: 480, fov: 60, distance: 3, pitch: 25, quality: 90 };
  c.send(view({ ...base, seq: 1, yaw: 0 }));
  c.send(view({ ...base, seq: 2, yaw: 90 }));
  const f2 = await c.waitFrame(2);
  const img2 = decodeJpeg(f2.jpeg);
  assert.equal(img2.width, 640);
  assert.equal(img2.height, 480);
  assert.equal(f2.header.width, 640);
  assert.ok(f2.header.viewReceivedNs > 0 && f2.header.sentNs >= f2.header.viewReceivedNs);
  // seq 1 may have been superseded by seq 2 before it rendered (latest wins): ask again.
  c.send(view({ ...base, seq: 3, yaw: 0 }));
  const img1 = decodeJpeg((await c.waitFrame(3)).jpeg);
  const diff = meanAbsDiff(img1, img2);
  assert.ok(diff > 5, `yaw 0 and yaw 90 images differ by only ${diff.toFixed(2)}/255`);

  // The vehicle is in the picture: the same camera with and without the ROV differs at the
  // centre (the camera orbits a fixed target, the ROV's position a moment ago).
  const latest = c.texts.filter((m) => m.type === 'scene').at(-1);
  const target = latest.rov_pose.position;
  c.send(view({ ...base, seq: 4, yaw: 30, target, rov: false }));
  const without = decodeJpeg((await c.waitFrame(4)).jpeg);
  c.send(view({ ...base, seq: 5, yaw: 30, target, rov: true }));
  const withRov = decodeJpeg((await c.waitFrame(5)).jpeg);
  const centre = { x0: 280, y0: 200, w: 80, h: 80 };
  const corner = { x0: 0, y0: 0, w: 80, h: 80 };
  const dCentre = meanAbsDiff(withRov, without, centre);
  const dCorner = meanAbsDiff(withRov, without, corner);
  assert.ok(dCentre > 15, `ROV barely visible at the centre: diff ${dCentre.toFixed(2)}`);
  assert.ok(dCorner < 1, `image corner changed with the ROV: diff ${dCorner.toFixed(2)}`);
  c.close();
});

test('frames keep coming as the ROV moves, each for the latest view', async () => {
  const c = await connect(server.wsUrl);
  c.send(view({ seq: 10, width: 160, height: 120, max_fps: 30 }));
  // Many frames, interleaved with scene messages: a stream that stalls after a while fails here.
  await c.waitFor(() => c.frames.length >= 45, '45 frames', 20000);
  assert.ok(c.texts.filter((m) => m.type === 'scene').length >= 5, 'scene messages arrive too');
  const versions = c.frames.map((f) => f.header.sceneVersion);
  assert.ok(versions.at(-1) > versions[0], 'scene version advances');
  assert.ok(c.frames.every((f) => f.header.seq === 10));
  const numbers = c.frames.map((f) => f.header.frameNumber);
  assert.deepEqual(numbers, numbers.map((_, i) => numbers[0] + i), 'frame numbers count up by one');
  c.close();
});

test('ego views get the camera\'s own JPEG frames, identical bytes for every client', async () => {
  const a = await connect(server.wsUrl);
  const b = await connect(server.wsUrl);
  a.send(view({ seq: 1, mode: 'ego' }));
  b.send(view({ seq: 1, mode: 'ego' }));
  await a.waitFor(() => a.frames.length >= 3, '3 ego frames', 20000);
  const f = a.frames.at(-1);
  assert.equal(f.header.mode, 'ego');
  const img = decodeJpeg(f.jpeg);
  assert.deepEqual([img.width, img.height], [640, 480]);  // the camera's size, not the view's
  // Successive camera frames differ (the ROV moves), and a frame is never sent twice.
  assert.notDeepEqual(Buffer.from(a.frames[0].jpeg), Buffer.from(a.frames[1].jpeg));
  const times = a.frames.map((fr) => fr.header.captureTimeNs);
  assert.equal(new Set(times).size, times.length, 'each camera frame is sent once');
  // The other client got the very same bytes for the same camera frame: no per-client encode.
  const key = (fr) => fr.header.captureTimeNs;
  await b.waitFor(() => b.frames.some((fr) => key(fr) === key(f)), 'the same camera frame', 20000);
  const same = b.frames.find((fr) => key(fr) === key(f));
  assert.deepEqual(Buffer.from(same.jpeg), Buffer.from(f.jpeg));
  a.close();
  b.close();
});

test('eob views draw the ROV into past camera frames; f picks how far back', async () => {
  const c = await connect(server.wsUrl);
  // Let the buffer fill a little (the camera runs at 15 fps).
  await new Promise((r) => setTimeout(r, 2500));
  c.send(view({ seq: 1, mode: 'eob', f: 0, quality: 90 }));
  const near = await c.waitFrame(1, 20000);
  assert.equal(near.header.mode, 'eob');
  const nearImg = decodeJpeg(near.jpeg);
  assert.deepEqual([nearImg.width, nearImg.height], [640, 480]);
  c.send(view({ seq: 2, mode: 'eob', f: 25, quality: 90 }));
  const far = decodeJpeg((await c.waitFrame(2, 20000)).jpeg);
  // 25 frames back the ROV is ahead of the past camera: that picture differs from the newest
  // frame's (in which the ROV, at the camera, is invisible).
  const diff = meanAbsDiff(nearImg, far);
  assert.ok(diff > 2, `f=0 and f=25 differ by only ${diff.toFixed(2)}/255`);
  // Frames keep coming while the ROV moves.
  const n = c.frames.length;
  await c.waitFor(() => c.frames.length >= n + 3, 'more eob frames', 20000);
  c.close();
});

test('bad input gets an error and the session goes on; other clients are not disturbed', async () => {
  const watcher = await connect(server.wsUrl);
  watcher.send(view({ seq: 1, width: 160, height: 120 }));
  await watcher.waitFrame(1);

  const c = await connect(server.wsUrl);
  const cases = [
    ['{not json', 'bad_json'],
    ['[1,2,3]', 'bad_json'],
    [JSON.stringify({ type: 'fly_me_to_the_moon' }), 'bad_type'],
    [JSON.stringify({ type: 'view', mode: 'orbit', width: 'wide' }), 'bad_field'],
    [JSON.stringify({ type: 'view', mode: 'orbit', width: 100000 }), 'bad_field'],
    [JSON.stringify({ type: 'view', mode: 'orbit', yaw: null }), 'bad_field'],
    [JSON.stringify({ type: 'view', mode: 'orbit', points: 'yes' }), 'bad_field'],
    [JSON.stringify({ type: 'view', mode: 'orbit', target: [1, 2, 'x'] }), 'bad_field'],
    [JSON.stringify({ type: 'view', mode: 'follow', session: '424242' }), 'not_found'],
    [JSON.stringify({ type: 'playback', action: 'rewind' }), 'bad_field'],
    [JSON.stringify({ type: 'view', mode: 'eob', f: 10, back_s: 2 }), 'bad_field'],
    ['{"type":"view","pad":"' + 'x'.repeat(70000) + '"}', 'too_large'],
    [Buffer.from([0xde, 0xad, 0xbe, 0xef]), 'bad_type'],
  ];
  for (const [message, code] of cases) {
    const before = c.texts.length;
    c.send(message);
    const err = await c.waitText('error', { after: before });
    assert.equal(err.code, code, `for ${String(message).slice(0, 60)}: ${err.message}`);
    assert.ok(err.message.length > 0);
  }
  // Still served after all that.
  c.send(view({ seq: 99, width: 200, height: 150 }));
  const f = await c.waitFrame(99);
  assert.equal(decodeJpeg(f.jpeg).width, 200);
  // The watcher kept receiving frames throughout.
  const n = watcher.frames.length;
  await watcher.waitFor(() => watcher.frames.length > n + 2, 'more frames for the watcher');
  assert.equal(c.closed, null);
  c.close();
  watcher.close();
});

test('a client that vanishes mid-stream does not hurt the server', async () => {
  const raw = net.connect(server.port, '127.0.0.1');
  await new Promise((r) => raw.once('connect', r));
  raw.write('GET /ws HTTP/1.1\r\nHost: x\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n' +
            'Sec-WebSocket-Key: dGhlIHNhbXBsZSBub25jZQ==\r\nSec-WebSocket-Version: 13\r\n\r\n');
  raw.write(Buffer.from([0x81, 0xfe, 0x7f, 0xff, 1, 2, 3, 4, 5]));  // a 32 KiB frame, cut short
  raw.destroy();
  const c = await connect(server.wsUrl);
  c.send(view({ seq: 1, width: 64, height: 48 }));
  await c.waitFrame(1);
  c.close();
});

test('a second server on the same port fails with a clear message', async () => {
  const r = await runServer(['--demo', '--port', String(server.port)]);
  assert.equal(r.code, 2);
  assert.match(r.stderr, /already in use/);
});

test('unknown flags are reported', async () => {
  const r = await runServer(['--no-such-flag']);
  assert.equal(r.code, 2);
  assert.match(r.stderr, /unknown option '--no-such-flag'/);
});

test('a real vehicle mesh (the BlueROV2 OBJ from ../shared/data) is drawn instead of the procedural one', async () => {
  const model = new URL('../../../shared/data/bluerov2/bluerov2_phy.obj', import.meta.url).pathname;
  const s2 = await startServer(['--demo', '--port', '0', '--poses', 'truth', '--rov-model', model]);
  try {
    const c = await connect(s2.wsUrl);
    const scene = await c.waitText('scene');
    const base = { width: 320, height: 240, fov: 50, distance: 1.5, pitch: 30, yaw: 200, target: scene.rov_pose.position };
    c.send(view({ ...base, seq: 1, rov: false }));
    const without = decodeJpeg((await c.waitFrame(1)).jpeg);
    c.send(view({ ...base, seq: 2, rov: true }));
    const withRov = decodeJpeg((await c.waitFrame(2)).jpeg);
    const d = meanAbsDiff(withRov, without, { x0: 130, y0: 90, w: 60, h: 60 });
    assert.ok(d > 10, `the mesh is not at the centre (diff ${d.toFixed(2)})`);
    c.close();
  } finally {
    await s2.stop();
  }
});

test('a model file that does not exist is a clear start-up error', async () => {
  const r = await runServer(['--rov-model', '/no/such/rov.glb']);
  assert.equal(r.code, 2);
  assert.match(r.stderr, /'\/no\/such\/rov.glb' does not exist/);
});
