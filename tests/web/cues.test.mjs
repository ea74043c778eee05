// The orbit cues' geometry (issue 23) in Node: web/cues.js against a camera whose projection is
// known by hand.
import test from 'node:test';
import assert from 'node:assert/strict';
import { rotationFromQuaternion, toCamera, projectSegment, gridSpacing, cueGeometry, legendText } from '../../web/cues.js';

// 5 m above the world origin looking straight down: camera x = world x, camera y = world -y,
// camera z (forward) = world -z; a half turn about x. 640x480, fx = fy = 400.
const down = (extra = {}) => ({
  p_world_cam: [0, 0, 5], q_world_cam_xyzw: [1, 0, 0, 0], intrinsics: [400, 400, 320, 240],
  p_world_rov: [0, 0, 1.5], altitude_m: 1.5, ...extra,
});
const near = (a, b, tol = 1e-6) => a.forEach((v, i) => assert.ok(Math.abs(v - b[i]) < tol, `${a} vs ${b}`));

test('a world point lands where the pinhole model puts it', () => {
  near(rotationFromQuaternion([0, 0, 0, 1]).flat(), [1, 0, 0, 0, 1, 0, 0, 0, 1]);
  near(toCamera(down(), [1, 2, 0]), [1, -2, 5]);
  const [a, b] = projectSegment(down(), [0, 0, 0], [1, 2, 0]);
  near(a, [320, 240]);
  near(b, [320 + 400 / 5, 240 - 800 / 5]);
});

test('a segment crossing the camera plane is cut at the near plane, one behind it is dropped', () => {
  const side = down({ p_world_cam: [0, 0, 0], q_world_cam_xyzw: [Math.SQRT1_2, 0, 0, -Math.SQRT1_2] });
  // That camera looks along world +y (camera z); world -y is behind it.
  near(toCamera(side, [0, 3, 0]), [0, 0, 3]);
  assert.equal(projectSegment(side, [0, -1, 0], [0, -3, 0]), null);
  const cut = projectSegment(side, [1, -2, 0], [1, 2, 0]);
  assert.ok(cut && Math.abs(cut[0][0] - 320) > 400, 'the cut end is far out at the side, not mirrored');
});

test('the grid spacing grows with the distance; the drop line runs from the ROV to the ground', () => {
  assert.equal(gridSpacing(3), 1);
  assert.equal(gridSpacing(1), 0.5);
  assert.equal(gridSpacing(30), 10);
  const g = cueGeometry(down());
  assert.equal(g.groundZ, 0);
  assert.equal(g.spacing, 1);  // 3.5 m from the ROV
  const drop = g.segments.filter((s) => s.kind === 'drop');
  assert.equal(drop.length, 1);
  near(drop[0].from, [320, 240]);  // straight below the camera: one pixel
  near(drop[0].to, [320, 240]);
  assert.deepEqual(g.labels.map((l) => l.text), ['1 m', '2 m', '5 m', '1.50 m']);
  assert.ok(g.segments.filter((s) => s.kind === 'grid').length >= 40);
  assert.equal(cueGeometry(down(), { grid: false, rings: false }).segments.length, 1, 'the drop line alone');
  assert.equal(cueGeometry(down({ altitude_m: NaN })), null, 'no altitude: no ground to draw on');
  assert.equal(cueGeometry(null), null);
  assert.equal(legendText(g, { grid: true, rings: true }), 'grid 1 m · rings 1, 2, 5 m · dark gaps in the ground: no data');
  assert.equal(legendText(null), 'no altitude yet: no grid or drop line');
});
