// The instruments and alarms over the picture (issue 23) in Node: web/instruments.js.
import test from 'node:test';
import assert from 'node:assert/strict';
import { headingText, clockText, instrumentFields, alarms, clearanceOf } from '../../web/instruments.js';
import { NONE } from '../../web/hud.js';

const scene = (extra = {}) => ({
  rov_pose: { compass_deg: 80.4, heading_reference: 'map', pitch_deg: -59.6, roll_deg: 0.2 },
  dive_s: 3725.9, altitude_m: 0.82, alarm: { active: false, clearance: false, clearance_m: 0.5, camera: 'ok' },
  ...extra,
});

test('the heading reads as a compass, and says when it is not north', () => {
  assert.equal(headingText({ compass_deg: 80.4, heading_reference: 'map' }), 'HDG 080° (map)');
  assert.equal(headingText({ compass_deg: 359.7, heading_reference: 'north' }), 'HDG 000°');
  assert.equal(headingText({}), `HDG ${NONE}`);
});

test('the dive clock, and every field with its unit or a dash', () => {
  assert.equal(clockText(65.2), '1:05');
  assert.equal(clockText(3725.9), '1:02:05');
  assert.equal(clockText(undefined), NONE);
  const f = Object.fromEntries(instrumentFields(scene({ depth_m: 12.34, recording: { state: 'writing', elapsed_s: 83.4 } })).map((x) => [x.id, x.text]));
  assert.deepEqual(f, { heading: 'HDG 080° (map)', depth: 'DEPTH 12.3 m', altitude: 'ALT 0.82 m',
    attitude: 'PITCH −60° ROLL +0°', clock: 'DIVE 1:02:05', rec: 'REC 1:23', playback: '' });
  // No depth in the scene: Cockpit's, else a dash; no recording: nothing.
  const g = Object.fromEntries(instrumentFields(scene(), 7.25).map((x) => [x.id, x.text]));
  assert.equal(g.depth, 'DEPTH 7.3 m');
  assert.equal(g.rec, '');
  const replay = (playback) => instrumentFields(scene({ playback })).find((x) => x.id === 'playback').text;
  assert.equal(replay({ playing: false, speed: 1, t_s: 3, duration_s: 20 }), 'PAUSED');
  assert.equal(replay({ playing: true, speed: 2, t_s: 3, duration_s: 20 }), 'REPLAY 2×');
  assert.equal(replay({ playing: true, speed: 1, t_s: 3, duration_s: 20 }), 'REPLAY');
  assert.equal(Object.fromEntries(instrumentFields({}).map((x) => [x.id, x.text])).depth, `DEPTH ${NONE}`);
});

test('the clearance alarm: the server\'s, or the page\'s earlier one, never on SLAM units', () => {
  assert.deepEqual(alarms(scene()), []);
  assert.deepEqual(alarms(scene({ alarm: { clearance: true, clearance_m: 0.5, camera: 'ok' }, altitude_m: 0.3 })).map((a) => a.text),
    ['CLEARANCE 0.30 m (below 0.50 m)']);
  // The page warns from 1 m: 0.82 m is below it; a later threshold than the server's is ignored.
  assert.equal(clearanceOf(scene(), 1.0), 1.0);
  assert.equal(clearanceOf(scene(), 0.2), 0.5);
  assert.deepEqual(alarms(scene(), 1.0).map((a) => a.id), ['clearance']);
  // In SLAM units the altitude means no distance: no page alarm.
  assert.deepEqual(alarms(scene({ scale: { source: 'none', value: 1 } }), 1.0), []);
  // The camera's own alarms, after the clearance.
  assert.deepEqual(alarms(scene({ alarm: { clearance: true, clearance_m: 0.5, camera: 'blown_out' } })).map((a) => a.id), ['clearance', 'camera']);
  assert.match(alarms(scene({ alarm: { clearance: false, clearance_m: 0.5, camera: 'black' } }))[0].text, /CAMERA BLACK/);
});
