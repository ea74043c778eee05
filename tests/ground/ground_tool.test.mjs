// The ground pipeline against the synthetic dive's ground truth (issue 6), through the real tool:
// `egoexo-ground --sim ... --poses truth` writes summary.json, whose truth checks are asserted here
// (the goals of the issue: flat seabed normal error < 1 deg and inliers > 95 %; uneven seabed
// fused height RMSE < 2 % of the altitude; cave walls never labelled ground; holes reported).
import test from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { execFileSync, spawnSync } from 'node:child_process';
import { SOURCE_DIR } from '../lib/server.mjs';

const BIN = process.env.EGOEXO_GROUND ?? path.resolve('build/bin/egoexo-ground');
const OUT = process.env.EGOEXO_TEST_OUTPUT ?? '/tmp';

function run(name, args) {
  const out = path.join(OUT, `ground-${name}`);
  execFileSync(BIN, [...args, '--frames', '240', '--out', out, '--quiet'], { stdio: ['ignore', 'pipe', 'inherit'] });
  const summary = JSON.parse(fs.readFileSync(path.join(out, 'summary.json'), 'utf8'));
  const csv = fs.readFileSync(path.join(out, 'metrics.csv'), 'utf8').trim().split('\n');
  assert.equal(csv.length - 1, summary.keyframes, 'one CSV row per keyframe');
  assert.ok(fs.statSync(path.join(out, 'ground.ply')).size > 1000, 'the fused cells are written');
  return summary;
}

test('flat seabed, true poses: plane normals within 1 deg, inliers above 95 %', () => {
  const s = run('flat', ['--sim', 'lawnmower', '--flat']);
  assert.ok(s.keyframes >= 40, `keyframes ${s.keyframes}`);
  assert.equal(s.success_rate, 1);
  assert.ok(s.inlier_fraction > 0.95, `inliers ${s.inlier_fraction}`);
  assert.ok(s.truth.max_normal_error_deg < 1, `normal error ${s.truth.max_normal_error_deg} deg`);
  assert.ok(s.median_ms < 1000);  // sanity only: times are measured by bench_ground, not asserted
});

test('uneven seabed, true poses: fused height RMSE under 2 % of the altitude', () => {
  const s = run('uneven', ['--sim', 'lawnmower']);
  assert.ok(s.success_rate > 0.95, `success ${s.success_rate}`);
  const percent = (100 * s.truth.height_rmse_m) / s.truth.mean_altitude_m;
  assert.ok(percent < 2, `height RMSE ${s.truth.height_rmse_m} m = ${percent.toFixed(2)} % of the altitude`);
  assert.ok(s.truth.drawn_cells > 10000, `drawn cells ${s.truth.drawn_cells}`);
  assert.ok(s.truth.mean_normal_error_deg < 1, `normal error ${s.truth.mean_normal_error_deg}`);
});

test('cave, true poses: walls and ceiling never labelled ground', () => {
  const s = run('cave', ['--sim', 'cave']);
  assert.ok(s.success_rate > 0.9, `success ${s.success_rate}`);
  assert.ok(s.truth.ground_labels > 5000, `labels ${s.truth.ground_labels}`);
  assert.equal(s.truth.off_floor_labels, 0, 'points on the walls or ceiling labelled ground');
  const percent = (100 * s.truth.height_rmse_m) / s.truth.mean_altitude_m;
  assert.ok(percent < 2, `height RMSE ${percent.toFixed(2)} % of the altitude`);
});

test('bad input: a clear message naming the problem', () => {
  const missing = spawnSync(BIN, ['--images', '/nonexistent/rgb.txt', '--calib', '/nonexistent/calib.yaml', '--out', path.join(OUT, 'ground-bad')], { encoding: 'utf8' });
  assert.equal(missing.status, 2);
  assert.match(missing.stderr, /calib\.yaml/);
  const neither = spawnSync(BIN, ['--out', path.join(OUT, 'ground-bad')], { encoding: 'utf8' });
  assert.match(neither.stderr, /either --sim PATH or --images/);
  const unknown = spawnSync(BIN, ['--sim', 'lawnmower', '--out', path.join(OUT, 'ground-bad'), '--bogus'], { encoding: 'utf8' });
  assert.match(unknown.stderr, /unknown option '--bogus'/);
  const maskWithSim = spawnSync(BIN, ['--sim', 'lawnmower', '--mask', '/tmp/m.png', '--out', path.join(OUT, 'ground-bad')], { encoding: 'utf8' });
  assert.equal(maskWithSim.status, 2);
  assert.match(maskWithSim.stderr, /--mask is for --images/);
  const subvo = path.join(SOURCE_DIR, '..', 'shared', 'data', 'subvo');
  const noMask = spawnSync(BIN, ['--images', path.join(subvo, 'rgb.txt'), '--calib', path.join(subvo, 'calibration_estimated.yaml'), '--mask', '/nonexistent/mask.png', '--out', path.join(OUT, 'ground-bad-mask')], { encoding: 'utf8' });
  assert.equal(noMask.status, 2);
  assert.match(noMask.stderr, /\/nonexistent\/mask\.png/);
});

test('SLAM poses in the metric world from the simulated telemetry: the ground is fused in metres', () => {
  // The Sim(3) that best aligns the result to the truth then needs no scale of its own (in SLAM
  // units it needs ~2: a SLAM unit is the initial median depth), and the fused surface is no
  // rougher than in SLAM units (docs/TELEMETRY.md has the 450-frame numbers).
  const s = run('metric', ['--sim', 'lawnmower', '--poses', 'slam', '--telemetry', 'sim']);
  assert.ok(Math.abs(s.truth.scale_to_truth - 1) < 0.05, `scale to truth ${s.truth.scale_to_truth}`);
  // Issue 21's goal is 3 % over 450 frames (3.05 % there); these 240 frames give 2.45 %, 3.29 %
  // with the earlier defaults (patches to 4 altitudes, cells drawn from one keyframe).
  const percent = (100 * s.truth.height_rmse_m) / s.truth.mean_altitude_m;
  assert.ok(percent < 3, `height RMSE ${percent.toFixed(2)} % of the altitude`);
  const units = run('slam-units', ['--sim', 'lawnmower', '--poses', 'slam']);
  assert.ok(units.truth.scale_to_truth > 1.5, `SLAM units: scale to truth ${units.truth.scale_to_truth}`);
  const unitsPercent = (100 * units.truth.height_rmse_m) / units.truth.mean_altitude_m;
  assert.ok(percent < unitsPercent, `metres ${percent.toFixed(2)} % against SLAM units ${unitsPercent.toFixed(2)} %`);
});

test('external poses (issue 25): our ORB points mapped along another SLAM\'s trajectory give the ground our SLAM gives', () => {
  // Our SLAM's own run (written by the test above, or here), then its trajectory read back as an
  // external TUM file, and the simulator's true trajectory as one: each maps our ORB points with
  // the poses held fixed. Compared in square metres (cells of 0.04 units, times the Sim(3) scale to
  // the truth) and by the fused height's RMSE against the true seabed.
  const slamOut = path.join(OUT, 'ground-slam-units');
  const ours = fs.existsSync(path.join(slamOut, 'trajectory.txt'))
    ? JSON.parse(fs.readFileSync(path.join(slamOut, 'summary.json'), 'utf8'))
    : run('slam-units', ['--sim', 'lawnmower', '--poses', 'slam']);
  const area = (s) => s.truth.drawn_cells * (0.04 * s.truth.scale_to_truth) ** 2;
  for (const [name, file] of [['ext-slam', 'trajectory.txt'], ['ext-truth', 'truth.txt']]) {
    const s = run(name, ['--sim', 'lawnmower', '--poses', path.join(slamOut, file)]);
    assert.equal(s.poses, path.join(slamOut, file));
    assert.ok(s.success_rate > 0.95 && s.keyframes > 50, `${name}: ${s.keyframes} keyframes, success ${s.success_rate}`);
    const ratio = area(s) / area(ours);
    assert.ok(Math.abs(ratio - 1) < 0.1, `${name}: ${area(s).toFixed(1)} m² fused against our SLAM's ${area(ours).toFixed(1)} m²`);
    assert.ok(s.truth.height_rmse_m < 1.1 * ours.truth.height_rmse_m,
      `${name}: height RMSE ${s.truth.height_rmse_m.toFixed(4)} m against our SLAM's ${ours.truth.height_rmse_m.toFixed(4)} m`);
    console.log(`# ${name}: ${area(s).toFixed(1)} m² (ours ${area(ours).toFixed(1)}), height RMSE ${(100 * s.truth.height_rmse_m).toFixed(2)} cm (ours ${(100 * ours.truth.height_rmse_m).toFixed(2)})`);
  }
  // The true poses are metric: the Sim(3) to the truth is the identity.
  const truthRun = JSON.parse(fs.readFileSync(path.join(OUT, 'ground-ext-truth', 'summary.json'), 'utf8'));
  assert.ok(Math.abs(truthRun.truth.scale_to_truth - 1) < 1e-6);
  const bad = spawnSync(BIN, ['--sim', 'lawnmower', '--poses', path.join(OUT, 'no-such-trajectory.txt'), '--out', path.join(OUT, 'ground-bad')], { encoding: 'utf8' });
  assert.equal(bad.status, 2);
  assert.match(bad.stderr, /no-such-trajectory\.txt/);
});
