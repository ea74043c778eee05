// The HUD's formatting of the metric world (issue 21), in Node (web/hud.js is a plain ES module).
import test from 'node:test';
import assert from 'node:assert/strict';
import { scaleText, errorText, viewStatus, NONE } from '../../web/hud.js';

test('the scale says its value and source, and when it is settling or stale', () => {
  assert.equal(scaleText({ value: 2.0239, source: 'altimeter', fixed: true, stale: false }), '2.024 m/unit · altimeter');
  assert.equal(scaleText({ value: 1, source: 'none', fixed: true, stale: false }), 'SLAM units');
  assert.equal(scaleText({ value: 3.6, source: 'depth', fixed: false, stale: true }), '3.600 m/unit · depth · settling · stale');
  assert.equal(scaleText(undefined), NONE);
});

test('the estimate error shows position, heading and scale, a dash where undefined', () => {
  assert.equal(errorText({ position_m: 0.061, heading_deg: -2.94, scale_percent: 1.23 }), '0.06 m · -2.9 ° · 1.2 %');
  assert.equal(errorText({ position_m: 0.1, heading_deg: null, scale_percent: null }), `0.10 m · ${NONE} · ${NONE}`);
});

test('the view says when SLAM has no pose, and nothing while it tracks', () => {
  assert.match(viewStatus('lost', 'lost for 3 s'), /SLAM lost for 3 s: the views show the last tracked pose/);
  assert.match(viewStatus('initializing', 'initializing'), /no pose yet/);
  assert.equal(viewStatus('tracking', 'tracking'), null);
  assert.equal(viewStatus('ground_truth', 'ground_truth'), null);
});
