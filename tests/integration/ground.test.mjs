// The demo's ground (issue 6): the scene messages carry the fused ground's metrics and the
// altitude above it, and the orbit view draws the reconstruction, not the simulator's world: a
// top view over where the ROV has been shows the textured ground; the same view over seabed the
// camera has not seen yet shows only water (a real server, a real WebSocket client).
import test from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import Ajv from 'ajv';
import { startServer, SOURCE_DIR } from '../lib/server.mjs';
import { connect, decodeJpeg, meanAbsDiff } from '../lib/client.mjs';

const schema = JSON.parse(fs.readFileSync(path.join(SOURCE_DIR, 'proto', 'schema', 'scene.schema.json'), 'utf8'));
const validateScene = new Ajv({ allErrors: true, strict: false }).compile(schema);

// Standard deviation of the grey level over a window: texture, not flat water.
function greyStd(img, { x0, y0, w, h }) {
  let sum = 0, sq = 0;
  for (let y = y0; y < y0 + h; ++y) {
    for (let x = x0; x < x0 + w; ++x) {
      const i = (y * img.width + x) * 3;
      const g = (img.data[i] + img.data[i + 1] + img.data[i + 2]) / 3;
      sum += g;
      sq += g * g;
    }
  }
  const n = w * h;
  return Math.sqrt(Math.max(0, sq / n - (sum / n) ** 2));
}

test('the scene reports the fused ground, and the orbit view draws it where the ROV has been', async () => {
  const server = await startServer(['--demo', '--port', '0']);
  try {
    const c = await connect(server.wsUrl);
    const scene = await c.waitFor(
      () => c.texts.find((m) => m.type === 'scene' && m.ground && m.ground.tiles >= 4 && m.ground.keyframes >= 4),
      'a scene with fused ground tiles', 30000);
    assert.ok(validateScene(scene), JSON.stringify(validateScene.errors));
    assert.equal(scene.ground.metrics.success, true);
    assert.ok(scene.ground.metrics.inlier_fraction > 0.5, `inliers ${scene.ground.metrics.inlier_fraction}`);
    assert.ok(scene.ground.triangles > 1000, `triangles ${scene.ground.triangles}`);
    assert.ok(scene.ground.summary.success_rate > 0.9);
    assert.equal(scene.altitude_source, 'ground');
    assert.ok(scene.altitude_m > 0.5 && scene.altitude_m < 3, `altitude ${scene.altitude_m}`);

    // Top views, ROV hidden: over the ROV (the camera looks ahead and down, so the ground it
    // has seen lies around and ahead of it) and over a far corner of the simulated seabed.
    const p = scene.rov_pose.position;
    const heading = scene.rov_pose.heading_deg * Math.PI / 180;
    const ahead = [p[0] + 1.5 * Math.cos(heading), p[1] + 1.5 * Math.sin(heading), p[2] - 1.2];
    const base = { type: 'view', mode: 'orbit', width: 320, height: 240, fov: 60, distance: 4, pitch: 89, yaw: 0, quality: 90, rov: false };
    c.send(JSON.stringify({ ...base, seq: 1, target: ahead }));
    const seen = decodeJpeg((await c.waitFrame(1, 10000)).jpeg);
    c.send(JSON.stringify({ ...base, seq: 2, target: [17, 17, p[2] - 1.2] }));
    const unseen = decodeJpeg((await c.waitFrame(2, 10000)).jpeg);
    const centre = { x0: 110, y0: 70, w: 100, h: 100 };
    const dCentre = meanAbsDiff(seen, unseen, centre);
    assert.ok(dCentre > 8, `the seen ground looks like open water: diff ${dCentre.toFixed(2)}`);
    assert.ok(greyStd(seen, centre) > 3, `no texture on the fused ground: std ${greyStd(seen, centre).toFixed(2)}`);
    assert.ok(greyStd(unseen, centre) < 2, `texture where nothing was seen: std ${greyStd(unseen, centre).toFixed(2)}`);

    // Map points on request: the same view with "points" shows them (green and red dots).
    c.send(JSON.stringify({ ...base, seq: 3, target: ahead, pitch: 40, yaw: 200 }));
    const plain = decodeJpeg((await c.waitFrame(3, 10000)).jpeg);
    c.send(JSON.stringify({ ...base, seq: 4, target: ahead, pitch: 40, yaw: 200, points: true }));
    const dotted = decodeJpeg((await c.waitFrame(4, 10000)).jpeg);
    const dPoints = meanAbsDiff(plain, dotted);
    assert.ok(dPoints > 0.5, `map points not drawn: diff ${dPoints.toFixed(3)}`);

    // The ground grows as the dive goes on: later scenes have more keyframes and tiles.
    const later = await c.waitFor(
      () => c.texts.find((m) => m.type === 'scene' && m.ground && m.ground.keyframes >= scene.ground.keyframes + 4),
      'more ground keyframes', 20000);
    assert.ok(later.ground.tiles >= scene.ground.tiles, `${later.ground.tiles} < ${scene.ground.tiles}`);
    c.close();
  } finally {
    await server.stop();
  }
});
