// The demo on our SLAM (issues 4 and 21): the monocular SLAM runs on the camera frames in the
// server, with scale and gravity from the simulated telemetry, and the scene messages carry its
// state, map, scale and error against the truth as the page shows them (a real server, a real
// WebSocket client, the scene schema).
import test from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import Ajv from 'ajv';
import { startServer, runServer, SOURCE_DIR } from '../lib/server.mjs';
import { connect } from '../lib/client.mjs';

const schema = JSON.parse(fs.readFileSync(path.join(SOURCE_DIR, 'proto', 'schema', 'scene.schema.json'), 'utf8'));
const validateScene = new Ajv({ allErrors: true, strict: false }).compile(schema);

test('the demo runs the paper\'s pipeline: our SLAM tracks, the world is fixed from the simulated telemetry, and the estimate\'s error is reported', async () => {
  const server = await startServer(['--demo', '--port', '0']);
  try {
    const c = await connect(server.wsUrl);
    const first = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.slam), 'a scene with slam', 15000);
    assert.ok(validateScene(first), JSON.stringify(validateScene.errors));
    // The demo's camera runs at 15 fps: initialisation needs a few frames of motion. The
    // tracking state the page shows is SLAM's, not the truth's.
    const tracking = await c.waitFor(
      () => c.texts.find((m) => m.type === 'scene' && m.slam && m.slam.state === 'tracking' && m.slam.map_points > 100),
      'SLAM tracking with a map', 30000);
    assert.equal(tracking.tracking_state, 'tracking');
    assert.equal(tracking.map_points, tracking.slam.map_points);
    // The world: up from the simulated attitude, metres from the simulated altimeter.
    const fixed = await c.waitFor(
      () => c.texts.find((m) => m.type === 'scene' && m.scale?.fixed && m.estimate_error?.scale_percent != null),
      'a fixed metric world', 30000);
    assert.ok(validateScene(fixed), JSON.stringify(validateScene.errors));
    assert.equal(fixed.world_up_source, 'attitude');
    assert.equal(fixed.scale.source, 'altimeter');
    assert.ok(fixed.scale.samples >= 8, `samples ${fixed.scale.samples}`);
    assert.ok(Math.abs(fixed.estimate_error.scale_percent) < 5, `scale error ${fixed.estimate_error.scale_percent} %`);
    assert.ok(fixed.estimate_error.position_m < 0.2, `position error ${fixed.estimate_error.position_m} m`);
    // The compass's simulated bias (3°) is in the heading, not in up.
    assert.ok(Math.abs(fixed.estimate_error.heading_deg) < 6, `heading error ${fixed.estimate_error.heading_deg}°`);
    // The ROV flies at the survey's 1.2 m, drawn at its size: the altitude above the fused
    // ground is in metres.
    const withGround = await c.waitFor(
      () => c.texts.find((m) => m.type === 'scene' && m.version > fixed.version && m.altitude_m !== undefined && m.altitude_source === 'ground'),
      'an altitude above the fused ground', 20000);
    assert.ok(Math.abs(withGround.altitude_m - 1.2) < 0.25, `altitude ${withGround.altitude_m} m`);
    // Several seconds later it still tracks, in the same map, with more keyframes.
    const later = await c.waitFor(
      () => c.texts.find((m) => m.type === 'scene' && m.slam && m.version > withGround.version + 30 && m.slam.state !== 'initializing'),
      'a later scene', 20000);
    assert.equal(later.slam.map_id, tracking.slam.map_id, 'a new map was started');
    assert.ok(later.slam.keyframes > tracking.slam.keyframes, `${later.slam.keyframes} <= ${tracking.slam.keyframes}`);
    c.close();
  } finally {
    await server.stop();
  }
});

test('--poses truth --slam: the views from the truth, our SLAM beside it for its state', async () => {
  const server = await startServer(['--demo', '--port', '0', '--poses', 'truth', '--slam']);
  try {
    const c = await connect(server.wsUrl);
    const tracking = await c.waitFor(
      () => c.texts.find((m) => m.type === 'scene' && m.slam && m.slam.state === 'tracking' && m.slam.map_points > 100),
      'SLAM tracking with a map', 30000);
    assert.ok(validateScene(tracking), JSON.stringify(validateScene.errors));
    assert.ok(tracking.slam.keyframes >= 2, `keyframes ${tracking.slam.keyframes}`);
    assert.equal(tracking.tracking_state, 'ground_truth');
    assert.equal(tracking.scale, undefined);
    c.close();
  } finally {
    await server.stop();
  }
});

test('--poses truth without --slam: no slam field (the HUD shows map points as n/a)', async () => {
  const server = await startServer(['--demo', '--port', '0', '--poses', 'truth']);
  try {
    const c = await connect(server.wsUrl);
    const scene = await c.waitText('scene', { timeoutMs: 15000 });
    assert.equal(scene.slam, undefined);
    assert.equal(scene.map_points, undefined);
    assert.equal(scene.tracking_state, 'ground_truth');
    c.close();
  } finally {
    await server.stop();
  }
});

test('the demo\'s --poses is slam or truth', async () => {
  const r = await runServer(['--demo', '--poses', 'guess']);
  assert.equal(r.code, 2);
  assert.match(r.stderr, /the demo's --poses is slam \(the default\) or truth, got 'guess'/);
});
