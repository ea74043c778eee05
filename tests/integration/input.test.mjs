// A recorded dive as the server's input (issue 9): a synthetic dive written to disk by
// egoexo-sim (frames, calibration) is served with `--images LIST --calib FILE`: our SLAM tracks
// it, the scene reports it, and every view works (a real server, a real WebSocket client). Bad
// input gets a clear message; a calibration for another camera stops the input, not the server.
import test from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import Ajv from 'ajv';
import { startServer, runServer, SOURCE_DIR, SIM_BIN as SIM } from '../lib/server.mjs';
import { connect, decodeJpeg } from '../lib/client.mjs';

const OUT = process.env.EGOEXO_TEST_OUTPUT ?? '/tmp';
const DATA = path.join(SOURCE_DIR, '..', 'shared', 'data');
const schema = JSON.parse(fs.readFileSync(path.join(SOURCE_DIR, 'proto', 'schema', 'scene.schema.json'), 'utf8'));
const validateScene = new Ajv({ allErrors: true, strict: false }).compile(schema);

const dive = path.join(OUT, 'input-dive');
const video = path.join(dive, 'dive.avi');
const BIN = path.dirname(SIM);
test.before(() => {
  fs.rmSync(dive, { recursive: true, force: true });
  execFileSync(SIM, ['--path', 'lawnmower', '--frames', '150', '--out', dive, '--video', video], { stdio: 'ignore' });
});

// ATE (percent of the path) of egoexo-slam on `args`, against the dive's ground truth.
function atePercent(name, args) {
  const traj = path.join(OUT, `input-${name}.txt`);
  execFileSync(path.join(BIN, 'egoexo-slam'), [...args, '--calib', path.join(dive, 'calib.yaml'), '--out', traj, '--quiet'], { stdio: 'ignore' });
  const out = execFileSync(path.join(BIN, 'egoexo-eval'), ['ate', path.join(dive, 'groundtruth.txt'), traj, '--json'], { encoding: 'utf8' });
  return JSON.parse(out).rmse_percent_of_path;
}

test('a video written with OpenCV (Motion JPEG) tracks like its frames', async () => {
  const frames = atePercent('frames', ['--images', path.join(dive, 'rgb.txt')]);
  const fromVideo = atePercent('video', ['--video', video]);
  // Compression costs a little (q100 MJPEG: 0.55 % against 0.37 % on 240 frames); both are
  // well inside the SLAM goal of 1 % of the path.
  assert.ok(frames < 1, `frames: ATE ${frames} % of the path`);
  assert.ok(fromVideo < 1, `video: ATE ${fromVideo} % of the path`);
  assert.ok(fromVideo < frames + 0.5, `video ${fromVideo} % against frames ${frames} %`);
  // And the server serves it.
  const server = await startServer(['--port', '0', '--video', video, '--calib', path.join(dive, 'calib.yaml')]);
  try {
    const c = await connect(server.wsUrl);
    await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.tracking_state === 'tracking'), 'tracking the video', 30000);
    c.close();
  } finally {
    await server.stop();
  }
});

test('a recorded image list is tracked by our SLAM and served in every view', async () => {
  const server = await startServer(['--port', '0', '--images', path.join(dive, 'rgb.txt'), '--calib', path.join(dive, 'calib.yaml')]);
  try {
    const c = await connect(server.wsUrl);
    const tracking = await c.waitFor(
      () => c.texts.find((m) => m.type === 'scene' && m.tracking_state === 'tracking' && m.slam?.map_points > 100),
      'a scene with SLAM tracking', 30000);
    assert.ok(validateScene(tracking), JSON.stringify(validateScene.errors));
    // The camera's own frames at the calibration's size; the orbit and trailing views render.
    c.send(JSON.stringify({ type: 'view', seq: 1, mode: 'ego' }));
    const ego = decodeJpeg((await c.waitFrame(1, 10000)).jpeg);
    assert.deepEqual([ego.width, ego.height], [640, 480]);
    c.send(JSON.stringify({ type: 'view', seq: 2, mode: 'orbit', width: 320, height: 240, pitch: 40, distance: 2 }));
    assert.equal(decodeJpeg((await c.waitFrame(2, 10000)).jpeg).width, 320);
    c.send(JSON.stringify({ type: 'view', seq: 3, mode: 'eob', f: 10 }));
    assert.equal(decodeJpeg((await c.waitFrame(3, 10000)).jpeg).width, 640);
    // The whole file is processed; the ground was fused from the SLAM keyframes on the way.
    const ended = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.tracking_state === 'ended'), 'the end of the input', 60000);
    assert.ok(ended.ground && ended.ground.tiles > 0, `ground ${JSON.stringify(ended.ground)}`);
    assert.ok(ended.ground.summary.success_rate > 0.8, `ground success ${ended.ground.summary.success_rate}`);
    assert.equal(ended.altitude_source, 'ground');
    assert.equal(ended.slam.map_id, 0, 'one map over the whole dive');
    // The ROV moved along the dive (SLAM units: the median depth of the first map is 1).
    const scenes = c.texts.filter((m) => m.type === 'scene' && m.tracking_state === 'tracking');
    const a = scenes[0].rov_pose.position, b = ended.rov_pose.position;
    assert.ok(Math.hypot(b[0] - a[0], b[1] - a[1], b[2] - a[2]) > 0.5, `moved ${a} -> ${b}`);
    c.close();
  } finally {
    await server.stop();
  }
});

test('a calibration for another camera stops the input, not the server', async () => {
  const server = await startServer(['--port', '0', '--images', path.join(dive, 'rgb.txt'), '--calib', path.join(DATA, 'subvo', 'calibration_estimated.yaml')]);
  try {
    const c = await connect(server.wsUrl);
    await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.tracking_state === 'input_error'), 'input_error', 15000);
    await c.waitFor(() => /640x480 but calibration .*calibration_estimated.yaml says 1280x720/.test(server.stderr()), 'the message', 5000);
    const health = await (await fetch(`${server.url}healthz`)).json();
    assert.equal(health.status, 'ok');
    c.close();
  } finally {
    await server.stop();
  }
});

test('--poses: an external SLAM\'s TUM trajectory poses the frames instead of ours, and the ground is fused along it', async () => {
  // Our own SLAM's trajectory stands in for ORB-SLAM3's (same convention: the first camera's
  // frame as the world); written by the video test above, or here.
  const traj = path.join(OUT, 'input-frames.txt');
  if (!fs.existsSync(traj)) atePercent('frames', ['--images', path.join(dive, 'rgb.txt')]);
  const tum = fs.readFileSync(traj, 'utf8').trim().split('\n').filter((l) => !l.startsWith('#'));
  const server = await startServer(['--port', '0', '--images', path.join(dive, 'rgb.txt'), '--calib', path.join(dive, 'calib.yaml'), '--poses', traj]);
  try {
    const c = await connect(server.wsUrl);
    const ended = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.tracking_state === 'ended'), 'the end', 60000);
    const states = new Set(c.texts.filter((m) => m.type === 'scene').map((m) => m.tracking_state));
    assert.ok(states.has('external'), `states ${[...states]}`);
    assert.equal(ended.slam, undefined, 'our SLAM did not run');
    // Issue 25: the ground is fused from our ORB points mapped along the external poses.
    const ground = c.texts.filter((m) => m.type === 'scene' && m.ground).at(-1)?.ground;
    assert.ok(ground && ground.tiles > 0 && ground.keyframes > 5, `ground ${JSON.stringify(ground)}`);
    // The last pose is the trajectory's last one, turned into the z-up scene frame (x = camera
    // z, y = -camera x, z = -camera y), at --map-scale 1, and levelled through the default
    // mount's 20° tilt (up from the body: the world is fixed at the fifth keyframe, which the
    // points mapped along the poses now make; issue 21's tilt fix).
    const [, cx, cy, cz] = tum.at(-1).split(/\s+/).map(Number);
    const tilt = (20 * Math.PI) / 180;
    const tz = cz * Math.cos(tilt) - cy * Math.sin(tilt);
    const tx = cx;
    const ty = cz * Math.sin(tilt) + cy * Math.cos(tilt);
    c.send(JSON.stringify({ type: 'view', seq: 1, mode: 'eob', f: 5 }));
    assert.equal(decodeJpeg((await c.waitFrame(1, 10000)).jpeg).width, 640);
    const body = ended.rov_pose.position;
    // The body sits a few cm behind the camera (the mount): within 0.3 units of the camera.
    assert.ok(Math.hypot(body[0] - tz, body[1] + tx, body[2] + ty) < 0.3, `body ${body}, camera ${[tz, -tx, -ty]}`);
    c.close();
  } finally {
    await server.stop();
  }
});

test('real data: the SUBVO pool sequence runs as --images with its calibration, in every view', async () => {
  const subvo = path.join(DATA, 'subvo');
  const server = await startServer(['--port', '0', '--images', path.join(subvo, 'rgb.txt'), '--calib', path.join(subvo, 'calibration_estimated.yaml')]);
  try {
    const c = await connect(server.wsUrl);
    await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.tracking_state === 'tracking'), 'SLAM tracking SUBVO', 60000);
    c.send(JSON.stringify({ type: 'view', seq: 1, mode: 'ego' }));
    const ego = decodeJpeg((await c.waitFrame(1, 10000)).jpeg);
    assert.deepEqual([ego.width, ego.height], [1280, 720]);
    c.send(JSON.stringify({ type: 'view', seq: 2, mode: 'eob', f: 5 }));
    assert.equal(decodeJpeg((await c.waitFrame(2, 10000)).jpeg).width, 1280);
    c.send(JSON.stringify({ type: 'view', seq: 3, mode: 'orbit', width: 320, height: 240 }));
    assert.equal(decodeJpeg((await c.waitFrame(3, 10000)).jpeg).width, 320);
    c.close();
  } finally {
    await server.stop();
  }
});

test('a truncated video plays up to where it was cut; a file that is no video is refused', async () => {
  const cut = path.join(OUT, 'input-truncated.avi');
  const bytes = fs.readFileSync(video);
  fs.writeFileSync(cut, bytes.subarray(0, Math.floor(bytes.length / 3)));
  const server = await startServer(['--port', '0', '--video', cut, '--calib', path.join(dive, 'calib.yaml')]);
  try {
    const c = await connect(server.wsUrl);
    const ended = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.tracking_state === 'ended'), 'the end of the cut video', 60000);
    assert.ok(ended.stats === undefined || typeof ended.stats === 'object');
    const health = await (await fetch(`${server.url}healthz`)).json();
    assert.equal(health.status, 'ok');
    c.close();
  } finally {
    await server.stop();
  }
  const garbage = path.join(OUT, 'input-garbage.mp4');
  fs.writeFileSync(garbage, Buffer.alloc(50000, 7));
  const refused = await runServer(['--port', '0', '--video', garbage, '--calib', path.join(dive, 'calib.yaml')]);
  assert.equal(refused.code, 2);
  assert.match(refused.stderr, /cannot open video .*input-garbage\.mp4/);
});

test('an image folder named by timestamps (EuRoC) needs no frame rate; a static camera makes no map', async () => {
  const euroc = path.join(DATA, 'euroc-v101-micro');
  const server = await startServer(['--port', '0', '--images', path.join(euroc, 'cam0', 'data'), '--calib', path.join(SOURCE_DIR, 'tests', 'slam', 'calib_without_fps.yaml')]);
  try {
    assert.match(server.stderr(), /timestamps from the names/);
    const c = await connect(server.wsUrl);
    const ended = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.tracking_state === 'ended'), 'the end of the folder', 60000);
    assert.equal(ended.slam.state, 'initializing', 'a static camera must not initialise a map');
    c.send(JSON.stringify({ type: 'view', seq: 1, mode: 'ego' }));
    assert.deepEqual(Object.values((({ width, height }) => ({ width, height }))(decodeJpeg((await c.waitFrame(1, 10000)).jpeg))), [752, 480]);
    c.close();
  } finally {
    await server.stop();
  }
});

test('--realtime feeds the frames at their timestamps', async () => {
  // The 150-frame dive lasts 5 s at 30 fps: paced, its end cannot come sooner (a functional
  // property of pacing, not a speed measurement).
  const server = await startServer(['--port', '0', '--images', path.join(dive, 'rgb.txt'), '--calib', path.join(dive, 'calib.yaml'), '--realtime']);
  try {
    const c = await connect(server.wsUrl);
    const first = await c.waitText('scene', { timeoutMs: 10000 });
    const start = Date.now();
    await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.tracking_state === 'ended'), 'the end', 30000);
    const lines = fs.readFileSync(path.join(dive, 'rgb.txt'), 'utf8').trim().split('\n').filter((l) => !l.startsWith('#'));
    const span = Number(lines.at(-1).split(' ')[0]) - Number(lines[0].split(' ')[0]);
    assert.ok(first.version >= 1);
    assert.ok((Date.now() - start) / 1000 > span - 1.0, `ended after ${(Date.now() - start) / 1000} s of a ${span} s dive`);
    c.close();
  } finally {
    await server.stop();
  }
});

test('bad start-up input names the problem', async () => {
  const missing = await runServer(['--port', '0', '--images', path.join(dive, 'rgb.txt'), '--calib', '/no/such/calib.yaml']);
  assert.equal(missing.code, 2);
  assert.match(missing.stderr, /\/no\/such\/calib\.yaml/);
  const noCalib = await runServer(['--port', '0', '--images', path.join(dive, 'rgb.txt')]);
  assert.match(noCalib.stderr, /need --calib FILE/);
  const noInput = await runServer(['--port', '0', '--calib', path.join(dive, 'calib.yaml')]);
  assert.match(noInput.stderr, /need an input: --images, --video, --gst, --bluerov2 or --camera/);
  const noFile = await runServer(['--port', '0', '--video', '/no/such/dive.mp4', '--calib', path.join(dive, 'calib.yaml')]);
  assert.match(noFile.stderr, /\/no\/such\/dive\.mp4' does not exist/);
});
