// A recorded dive with its telemetry as the server's input (issue 21): a synthetic dive written
// by egoexo-sim with --telemetry (seed 2111, used nowhere else) is served with --images and
// --telemetry; the scene must come out level and in metres, checked against the dive's truth.
// Without telemetry the scene is still level (up from the body through the camera mount); the
// old code put up along the tilted camera's -y, so a level dive climbed at about 20°. The ground
// is the same whatever --map-scale says. Bad telemetry gets a message and a running server.
import test from 'node:test';
import assert from 'node:assert/strict';
import dgram from 'node:dgram';
import fs from 'node:fs';
import zlib from 'node:zlib';
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import { startServer, runServer, SIM_BIN as SIM } from '../lib/server.mjs';
import { connect } from '../lib/client.mjs';
import { WebSocketServer } from 'ws';
import { tlogRecords, resign } from '../lib/mavlink.mjs';

const OUT = process.env.EGOEXO_TEST_OUTPUT ?? '/tmp';
const dive = path.join(OUT, 'telemetry-dive');
const calib = path.join(dive, 'calib.yaml');
const frames = path.join(dive, 'rgb.txt');

test.before(() => {
  fs.rmSync(dive, { recursive: true, force: true });
  execFileSync(SIM, ['--path', 'lawnmower', '--seed', '2111', '--frames', '240', '--out', dive, '--telemetry'], { stdio: 'ignore' });
});

// The true camera centres (groundtruth.txt, TUM: t x y z qx qy qz qw) and altitudes (frames.csv).
function truth() {
  const poses = fs.readFileSync(path.join(dive, 'groundtruth.txt'), 'utf8').trim().split('\n')
    .filter((l) => !l.startsWith('#')).map((l) => l.trim().split(/\s+/).map(Number));
  const altitudes = fs.readFileSync(path.join(dive, 'frames.csv'), 'utf8').trim().split('\n').slice(1)
    .map((l) => Number(l.split(',')[2]));
  return { centres: poses.map((p) => [p[1], p[2], p[3]]), altitudes };
}

// Serves the dive to the end; returns the last scene, the whole trajectory and stderr.
async function serveToEnd(extra) {
  const server = await startServer(['--port', '0', '--images', frames, '--calib', calib, ...extra]);
  try {
    const c = await connect(server.wsUrl);
    const end = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.tracking_state === 'ended'), 'the end of the input', 120000);
    let path = [];
    for (const m of c.texts) {
      if (m.type !== 'scene' || !m.trajectory) continue;
      path = path.slice(0, m.trajectory.start).concat(m.trajectory.points);
    }
    const altitudes = c.texts.filter((m) => m.type === 'scene' && m.altitude_source === 'ground').map((m) => m.altitude_m);
    c.close();
    return { end, path, altitudes, stderr: server.stderr() };
  } finally {
    await server.stop();
  }
}

const length = (pts) => pts.slice(1).reduce((sum, p, i) => sum + Math.hypot(p[0] - pts[i][0], p[1] - pts[i][1], p[2] - pts[i][2]), 0);
// The path's climb: its end-to-end rise over its horizontal run, in degrees.
function climbDeg(pts) {
  const a = pts[0], b = pts[pts.length - 1];
  return (Math.atan2(b[2] - a[2], Math.hypot(b[0] - a[0], b[1] - a[1])) * 180) / Math.PI;
}

test('with the tlog: up from the attitude, metres from the altimeter; the path and the altitude match the truth', async () => {
  const t = truth();
  const r = await serveToEnd(['--telemetry', path.join(dive, 'telemetry.tlog')]);
  // The tlog's clock is UNIX time, the frames' starts at 0: the first samples are taken together.
  assert.match(r.stderr, /the telemetry's first sample is taken as the first frame's time/);
  assert.equal(r.end.world_up_source, 'attitude');
  assert.equal(r.end.scale.source, 'altimeter', JSON.stringify(r.end.scale));
  assert.ok(r.end.scale.fixed);
  assert.ok(r.path.length >= 5, `path of ${r.path.length} points`);
  const climb = climbDeg(r.path), trueClimb = climbDeg(t.centres);
  assert.ok(Math.abs(climb - trueClimb) < 1.5, `climb ${climb.toFixed(2)}° against the truth's ${trueClimb.toFixed(2)}°`);
  // The path starts at the first keyframe, a few frames in: compare lengths per frame travelled.
  const ratio = length(r.path) / length(t.centres);
  assert.ok(ratio > 0.85 && ratio < 1.05, `path length ratio ${ratio.toFixed(3)}`);
  const altitude = r.altitudes[r.altitudes.length - 1];
  const trueAltitude = t.altitudes.reduce((a, b) => a + b) / t.altitudes.length;
  assert.ok(Math.abs(altitude / trueAltitude - 1) < 0.1, `altitude ${altitude} m against the truth's ${trueAltitude.toFixed(3)} m`);
});

test('with the CSV on the frames\' own clock: aligned by the timestamps, the same world', async () => {
  const r = await serveToEnd(['--telemetry', path.join(dive, 'telemetry.csv')]);
  assert.match(r.stderr, /telemetry aligned to the frames by their timestamps/);
  assert.equal(r.end.scale.source, 'altimeter');
  assert.equal(r.end.world_up_source, 'attitude');
});

test('without telemetry the scene is still level (up from the body through the mount), in SLAM units', async () => {
  const t = truth();
  const r = await serveToEnd([]);
  assert.equal(r.end.world_up_source, 'body');
  assert.equal(r.end.scale.source, 'none');
  const climb = climbDeg(r.path), trueClimb = climbDeg(t.centres);
  // The old code drew this level dive climbing at about 20° (the camera's tilt in its mount).
  assert.ok(Math.abs(climb - trueClimb) < 3, `climb ${climb.toFixed(2)}° against the truth's ${trueClimb.toFixed(2)}°`);
  assert.match(r.stderr, /nothing gives the scale; give the vehicle's telemetry/);
});

test('the ground is the same whatever --map-scale says: same inliers, same tiles', async () => {
  const small = await serveToEnd(['--map-scale', '0.3']);
  const large = await serveToEnd(['--map-scale', '3']);
  assert.ok(small.end.ground && large.end.ground, 'both have a ground');
  assert.equal(small.end.ground.keyframes, large.end.ground.keyframes);
  assert.equal(small.end.ground.tiles, large.end.ground.tiles);
  assert.ok(Math.abs(small.end.ground.summary.inlier_fraction - large.end.ground.summary.inlier_fraction) < 1e-6,
    `inliers ${small.end.ground.summary.inlier_fraction} at 0.3 against ${large.end.ground.summary.inlier_fraction} at 3`);
  assert.equal(small.end.scale.source, 'manual');
  assert.equal(small.end.scale.value, 0.3);
  assert.equal(large.end.scale.value, 3);
});

test('bad telemetry files are named at start-up', async () => {
  const csv = path.join(OUT, 'telemetry-missing.csv');
  fs.writeFileSync(csv, 't_s,depth_m,altitude_m\n0,1,2\n0.1,1\n');
  const r1 = await runServer(['--images', frames, '--calib', calib, '--telemetry', csv]);
  assert.equal(r1.code, 2);
  assert.match(r1.stderr, /telemetry CSV '.*telemetry-missing.csv' line 3: 2 cells, the header has 3/);
  const r2 = await runServer(['--images', frames, '--calib', calib, '--telemetry', path.join(OUT, 'no-such.tlog')]);
  assert.equal(r2.code, 2);
  assert.match(r2.stderr, /no-such.tlog' cannot be read/);
  const r3 = await runServer(['--images', frames, '--calib', calib, '--mavlink', 'tcp:1.2.3.4']);
  assert.equal(r3.code, 2);
  assert.match(r3.stderr, /expected udp:ADDR:PORT/);
});

test('a tlog whose clock is far from the frames\': a message, no telemetry, the dive still served', async () => {
  // The frames stamped with a UNIX time of 2020; the tlog is of 2026.
  const list = path.join(dive, 'rgb-2020.txt');
  fs.writeFileSync(list, fs.readFileSync(frames, 'utf8').split('\n')
    .map((l) => (/^[\d.]+ /.test(l) ? `${(1.6e9 + Number(l.split(' ')[0])).toFixed(6)} ${path.join(dive, l.split(' ')[1])}` : l)).join('\n'));
  const server = await startServer(['--port', '0', '--images', list, '--calib', calib, '--telemetry', path.join(dive, 'telemetry.tlog')]);
  try {
    const c = await connect(server.wsUrl);
    const end = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.tracking_state === 'ended'), 'the end of the input', 120000);
    assert.match(server.stderr(), /hours away\): no telemetry is used; give --telemetry-offset S/);
    assert.equal(end.world_up_source, 'body');
    assert.ok(end.slam.map_points > 100);
    c.close();
  } finally {
    await server.stop();
  }
});

test('MAVLink over UDP: bad datagrams are counted and dropped, good ones used; telemetry that stops is flagged stale', async () => {
  // The dive in real time (8 s), with the simulator's tlog frames sent over UDP for its first
  // seconds, mixed with random bytes, CRC failures, truncated frames and another system's.
  const server = await startServer(['--port', '0', '--images', frames, '--calib', calib, '--realtime', '--mavlink', 'udp:127.0.0.1:0']);
  const sock = dgram.createSocket('udp4');
  try {
    const port = Number(server.stderr().match(/MAVLink telemetry on udp 127\.0\.0\.1:(\d+)/)?.[1]);
    assert.ok(port > 0, server.stderr());
    const c = await connect(server.wsUrl);
    const records = tlogRecords(path.join(dive, 'telemetry.tlog'));
    const send = (buf) => new Promise((resolve) => sock.send(buf, port, '127.0.0.1', resolve));
    let bad = 0;
    const t0 = Date.now();
    let during;
    for (const { frame } of records.slice(0, 4 * 30)) {  // 3 s of samples (4 frames each 0.1 s)
      await send(frame);
      const crc = Buffer.from(frame); crc[crc.length - 3] ^= 0x10; await send(crc); bad++;
      await send(frame.subarray(0, frame.length - 4)); bad++;
      const other = resign(Buffer.from(frame)); other[5] = 42; resign(other); await send(other); bad++;
      await send(Buffer.from(Array.from({ length: 64 }, () => (Math.random() * 256) | 0)));
      await new Promise((r) => setTimeout(r, 25));
      during ??= c.texts.find((m) => m.type === 'scene' && m.stats?.telemetry_frames_per_s > 10 && m.stats?.telemetry_dropped_per_s > 10);
    }
    const sent = Date.now() - t0;
    // The scene's stats are per second: the good frames were taken and the bad ones counted.
    assert.ok(during, `no scene with telemetry rates: ${JSON.stringify(c.texts.filter((m) => m.type === 'scene').pop()?.stats)}`);
    assert.ok(bad > 300);
    // Then nothing: the scale holds and is flagged stale.
    const stale = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.scale?.stale), 'a stale telemetry flag', 20000);
    assert.ok(stale.scale.value > 0);
    assert.ok(sent < 20000);
    const health = await fetch(`${server.url}healthz`);
    assert.equal(health.status, 200);
    c.close();
  } finally {
    sock.close();
    await server.stop();
  }
});

test('--telemetry page: the pilot\'s telemetry messages give the world; observers may not send them; without the flag they are refused', async () => {
  process.env.EGOEXO_PILOT_TOKEN = 'telemetry-test-pilot';
  const rows = fs.readFileSync(path.join(dive, 'telemetry.csv'), 'utf8').trim().split('\n').slice(1)
    .map((l) => l.split(',').map((x) => (x === '' ? null : Number(x))));
  const server = await startServer(['--port', '0', '--images', frames, '--calib', calib, '--realtime', '--telemetry', 'page']);
  try {
    const pilot = await connect(server.wsUrl, 'pilot', 'telemetry-test-pilot');
    const welcome = pilot.texts.find((m) => m.type === 'welcome');
    assert.equal(welcome.takes_telemetry, true);
    const observer = await connect(server.wsUrl);
    observer.send(JSON.stringify({ type: 'telemetry', depth_m: 3 }));
    const refused = await observer.waitFor(() => observer.texts.find((m) => m.type === 'error'), 'an error', 5000);
    assert.equal(refused.code, 'not_allowed');
    // The CSV's rows at their dive times (the frames play in real time from the start).
    const t0 = Date.now();
    for (const [t, depth, roll, pitch, yaw, altitude] of rows) {
      const wait = t * 1000 - (Date.now() - t0);
      if (wait > 0) await new Promise((r) => setTimeout(r, wait));
      pilot.send(JSON.stringify({ type: 'telemetry', depth_m: depth, roll_deg: roll, pitch_deg: pitch, yaw_deg: yaw, altitude_m: altitude }));
    }
    const fixed = await pilot.waitFor(() => pilot.texts.find((m) => m.type === 'scene' && m.scale?.fixed), 'a fixed world', 20000);
    assert.equal(fixed.world_up_source, 'attitude');
    assert.equal(fixed.scale.source, 'altimeter', JSON.stringify(fixed.scale));
    assert.equal(pilot.texts.filter((m) => m.type === 'error').length, 0, JSON.stringify(pilot.texts.filter((m) => m.type === 'error')));
    pilot.close();
    observer.close();
  } finally {
    await server.stop();
  }
  const plain = await startServer(['--port', '0', '--images', frames, '--calib', calib]);
  try {
    const pilot = await connect(plain.wsUrl, 'pilot', 'telemetry-test-pilot');
    assert.equal(pilot.texts.find((m) => m.type === 'welcome').takes_telemetry, false);
    pilot.send(JSON.stringify({ type: 'telemetry', depth_m: 3 }));
    const e = await pilot.waitFor(() => pilot.texts.find((m) => m.type === 'error'), 'an error', 5000);
    assert.equal(e.code, 'unsupported');
    assert.match(e.message, /--telemetry page/);
    pilot.close();
  } finally {
    await plain.stop();
  }
});

test('--mavlink2rest: BlueOS\'s JSON stream over a WebSocket (a real ws server here) gives the world; bad messages are counted, the server serves on', async () => {
  // mavlink2rest's messages, as BlueOS sends them, made from the dive's telemetry CSV.
  const rows = fs.readFileSync(path.join(dive, 'telemetry.csv'), 'utf8').trim().split('\n').slice(1)
    .map((l) => l.split(',').map((x) => (x === '' ? null : Number(x))));
  const header = (sys) => ({ system_id: sys, component_id: 1, sequence: 0 });
  const rad = Math.PI / 180;
  const wss = new WebSocketServer({ port: 0, path: '/mavlink2rest/ws/mavlink' });
  await new Promise((r) => wss.on('listening', r));
  let paths = [];
  wss.on('connection', async (ws, req) => {
    paths.push(req.url);
    const t0 = Date.now();
    for (const [t, depth, roll, pitch, yaw, altitude] of rows) {
      const wait = t * 1000 - (Date.now() - t0);
      if (wait > 0) await new Promise((r) => setTimeout(r, wait));
      if (ws.readyState !== 1) return;
      ws.send(JSON.stringify({ header: header(1), message: { type: 'ATTITUDE', time_boot_ms: Math.round(t * 1000), roll: roll * rad, pitch: pitch * rad, yaw: yaw * rad, rollspeed: 0, pitchspeed: 0, yawspeed: 0 } }));
      ws.send(JSON.stringify({ header: header(1), message: { type: 'GLOBAL_POSITION_INT', relative_alt: Math.round(-depth * 1000) } }));
      ws.send(JSON.stringify({ header: { system_id: 1, component_id: 194, sequence: 0 }, message: { type: 'DISTANCE_SENSOR', min_distance: 30, max_distance: 3000, current_distance: altitude === null ? 0 : Math.round(altitude * 100), mavtype: { type: 'MAV_DISTANCE_SENSOR_ULTRASOUND' }, id: 1, orientation: { type: 'MAV_SENSOR_ROTATION_PITCH_270' }, covariance: 0 } }));
      // Noise a link may carry: another system, a message we do not use, broken JSON.
      ws.send(JSON.stringify({ header: header(255), message: { type: 'ATTITUDE', roll: 1, pitch: 1, yaw: 1 } }));
      ws.send(JSON.stringify({ header: header(1), message: { type: 'HEARTBEAT' } }));
      ws.send('{"header": {"system_id": 1}, "message": ');
    }
  });
  const port = wss.address().port;
  const server = await startServer(['--port', '0', '--images', frames, '--calib', calib, '--realtime', '--mavlink2rest', `ws://127.0.0.1:${port}/mavlink2rest/ws/mavlink`]);
  try {
    const c = await connect(server.wsUrl);
    const fixed = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.scale?.fixed), 'a fixed world', 30000);
    assert.equal(fixed.world_up_source, 'attitude');
    assert.equal(fixed.scale.source, 'altimeter', JSON.stringify(fixed.scale));
    const rates = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.stats?.telemetry_frames_per_s > 5 && m.stats?.telemetry_dropped_per_s > 5), 'telemetry rates', 10000);
    assert.ok(rates);
    assert.deepEqual(paths, ['/mavlink2rest/ws/mavlink']);
    c.close();
  } finally {
    await server.stop();
    await new Promise((r) => wss.close(r));
  }
  // Nothing listening: the server says so and serves the dive without telemetry.
  const lonely = await startServer(['--port', '0', '--images', frames, '--calib', calib, '--mavlink2rest', `ws://127.0.0.1:${port}/mavlink2rest/ws/mavlink`]);
  try {
    const c = await connect(lonely.wsUrl);
    const end = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.tracking_state === 'ended'), 'the end', 120000);
    assert.equal(end.world_up_source, 'body');
    assert.match(lonely.stderr(), /mavlink2rest ws:\/\/127\.0\.0\.1:\d+\/mavlink2rest\/ws\/mavlink: .*retrying every 2 s/);
    c.close();
  } finally {
    await lonely.stop();
  }
});

test('when SLAM starts a new map, the old map\'s ground and path stay drawn, dimmed, placed by depth and heading', async () => {
  // A dive that loses the camera for 15 black frames and comes back 4 s further on, where the
  // old map cannot relocalise it: SLAM starts a new map (seed 2112).
  const gap = path.join(OUT, 'telemetry-gap');
  fs.rmSync(gap, { recursive: true, force: true });
  execFileSync(SIM, ['--path', 'lawnmower', '--seed', '2112', '--frames', '360', '--out', gap, '--telemetry'], { stdio: 'ignore' });
  fs.writeFileSync(path.join(gap, 'black.png'), blackPng(640, 480));
  const lines = fs.readFileSync(path.join(gap, 'rgb.txt'), 'utf8').split('\n').filter((l) => /^[\d.]+ /.test(l));
  const list = lines.flatMap((l, i) => (i < 120 || i >= 240 ? [l] : i < 135 ? [`${l.split(' ')[0]} black.png`] : []));
  fs.writeFileSync(path.join(gap, 'gap.txt'), list.join('\n') + '\n');
  const args = ['--port', '0', '--images', path.join(gap, 'gap.txt'), '--calib', path.join(gap, 'calib.yaml')];
  const serve = async (extra) => {
    const server = await startServer([...args, ...extra]);
    try {
      const c = await connect(server.wsUrl);
      const end = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.tracking_state === 'ended'), 'the end', 120000);
      const past = c.texts.filter((m) => m.type === 'scene' && m.past_paths !== undefined).pop()?.past_paths;
      // A client that comes later gets them at once.
      const late = await connect(server.wsUrl);
      const first = await late.waitFor(() => late.texts.find((m) => m.type === 'scene'), 'a scene', 5000);
      late.close();
      c.close();
      return { end, past, latePast: first.past_paths, stderr: server.stderr() };
    } finally {
      await server.stop();
    }
  };
  const withTelemetry = await serve(['--telemetry', path.join(gap, 'telemetry.csv')]);
  assert.match(withTelemetry.stderr, /SLAM started map 1/);
  assert.match(withTelemetry.stderr, /map 0 placed in map 1 by depth and heading \(\d+ tiles, \d+ path points, shown dimmed\)/);
  assert.equal(withTelemetry.end.past_maps, 1);
  // The minimap's share: the old map's path, in metres, sent once per change.
  assert.equal(withTelemetry.past.length, 1);
  assert.ok(withTelemetry.past[0].length >= 5, `old path of ${withTelemetry.past[0].length} points`);
  assert.deepEqual(withTelemetry.latePast, withTelemetry.past);
  // Without the compass and metres the old map cannot be placed: it is not drawn in a wrong place.
  const without = await serve([]);
  assert.match(without.stderr, /map 0 cannot be placed in map 1/);
  assert.equal(without.end.past_maps, undefined);
});

// A black RGB PNG (for the frames of a lost camera), written with zlib.
function blackPng(width, height) {
  const crcTable = Array.from({ length: 256 }, (_, n) => {
    let c = n;
    for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
    return c >>> 0;
  });
  const crc32 = (buf) => { let c = 0xffffffff; for (const b of buf) c = crcTable[(c ^ b) & 0xff] ^ (c >>> 8); return (c ^ 0xffffffff) >>> 0; };
  const chunk = (type, data) => {
    const t = Buffer.concat([Buffer.from(type), data]);
    const len = Buffer.alloc(4); len.writeUInt32BE(data.length);
    const crc = Buffer.alloc(4); crc.writeUInt32BE(crc32(t));
    return Buffer.concat([len, t, crc]);
  };
  const ihdr = Buffer.alloc(13);
  ihdr.writeUInt32BE(width, 0); ihdr.writeUInt32BE(height, 4);
  ihdr[8] = 8; ihdr[9] = 2;
  const raw = Buffer.alloc((width * 3 + 1) * height);
  return Buffer.concat([Buffer.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]), chunk('IHDR', ihdr),
    chunk('IDAT', zlib.deflateSync(raw)), chunk('IEND', Buffer.alloc(0))]);
}
