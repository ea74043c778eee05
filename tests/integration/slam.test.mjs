// The demo with --slam (issue 4): the monocular SLAM runs on the camera frames in the server,
// and the scene messages carry its state and map as the page shows them (a real server, a real
// WebSocket client, the scene schema).
import test from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import Ajv from 'ajv';
import { startServer, SOURCE_DIR } from '../lib/server.mjs';
import { connect } from '../lib/client.mjs';

const schema = JSON.parse(fs.readFileSync(path.join(SOURCE_DIR, 'proto', 'schema', 'scene.schema.json'), 'utf8'));
const validateScene = new Ajv({ allErrors: true, strict: false }).compile(schema);

test('with --slam the scene reports SLAM initialising, then tracking with a growing map', async () => {
  const server = await startServer(['--demo', '--port', '0', '--slam']);
  try {
    const c = await connect(server.wsUrl);
    const first = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.slam), 'a scene with slam', 15000);
    assert.ok(validateScene(first), JSON.stringify(validateScene.errors));
    // The demo's camera runs at 15 fps: initialisation needs a few frames of motion.
    const tracking = await c.waitFor(
      () => c.texts.find((m) => m.type === 'scene' && m.slam && m.slam.state === 'tracking' && m.slam.map_points > 100),
      'SLAM tracking with a map', 30000);
    assert.ok(validateScene(tracking), JSON.stringify(validateScene.errors));
    assert.equal(tracking.map_points, tracking.slam.map_points);
    assert.ok(tracking.slam.keyframes >= 2, `keyframes ${tracking.slam.keyframes}`);
    assert.ok(tracking.slam.tracked_points >= 30, `tracked ${tracking.slam.tracked_points}`);
    // Several seconds later it still tracks, in the same map, with more keyframes.
    const later = await c.waitFor(
      () => c.texts.find((m) => m.type === 'scene' && m.slam && m.version > tracking.version + 60 && m.slam.state !== 'initializing'),
      'a later scene', 20000);
    assert.equal(later.slam.map_id, tracking.slam.map_id, 'a new map was started');
    assert.ok(later.slam.keyframes > tracking.slam.keyframes, `${later.slam.keyframes} <= ${tracking.slam.keyframes}`);
    // The views still come from the dive's true poses (no metric scale without issue 6).
    assert.equal(later.tracking_state, 'ground_truth');
    c.close();
  } finally {
    await server.stop();
  }
});

test('without --slam there is no slam field (the HUD shows map points as n/a)', async () => {
  const server = await startServer(['--demo', '--port', '0']);
  try {
    const c = await connect(server.wsUrl);
    const scene = await c.waitText('scene', { timeoutMs: 15000 });
    assert.equal(scene.slam, undefined);
    assert.equal(scene.map_points, undefined);
    c.close();
  } finally {
    await server.stop();
  }
});
