// The SLAM tools' per-map output and per-stretch evaluation (issue 4): egoexo-slam --out-maps
// on real frames, egoexo-eval ate --split-gaps on trajectories with a known answer and on the
// real SUBVO ground truth, and their errors.
import test from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { spawnSync } from 'node:child_process';
import { SOURCE_DIR } from '../lib/server.mjs';

const BIN = process.env.EGOEXO_BIN ?? path.join(SOURCE_DIR, 'build', 'bin');
const BASE = process.env.EGOEXO_TEST_OUTPUT ?? '/tmp';
fs.mkdirSync(BASE, { recursive: true });
const OUT = fs.mkdtempSync(path.join(BASE, 'slam-tools-'));
const DATA = path.join(SOURCE_DIR, '..', 'shared', 'data');

function run(tool, args) {
  return spawnSync(path.join(BIN, tool), args, { encoding: 'utf8' });
}

function writeTum(file, rows) {
  fs.writeFileSync(file, rows.map(([t, x, y, z]) => `${t} ${x} ${y} ${z} 0 0 0 1`).join('\n') + '\n');
}

test('egoexo-slam --out-maps writes every map; its largest is --out', () => {
  const k = path.join(DATA, 'kitti-odometry-00-f0-90');
  const prefix = path.join(OUT, 'kitti');
  const r = run('egoexo-slam', ['--quiet', '--images', path.join(k, 'rgb.txt'), '--calib', path.join(k, 'calib.yaml'),
    '--max-frames', '40', '--out', `${prefix}.txt`, '--out-maps', prefix]);
  assert.equal(r.status, 0, r.stderr);
  assert.match(r.stdout, /wrote \d+ poses of map 0 to .*kitti\.map0\.txt/);
  const main = fs.readFileSync(`${prefix}.txt`, 'utf8');
  assert.ok(main.trim().split('\n').filter((l) => !l.startsWith('#')).length >= 30);
  // One map here (40 frames of a road), so it is the largest.
  assert.ok(!fs.existsSync(`${prefix}.map1.txt`), 'a second map');
  assert.equal(fs.readFileSync(`${prefix}.map0.txt`, 'utf8'), main);
});

test('egoexo-eval --split-gaps aligns each stretch between gaps on its own, over several estimates', () => {
  // Ground truth: 20 poses 1 s apart along x, a 10 s gap, 20 more along z.
  const gt = [];
  for (let i = 0; i < 20; ++i) gt.push([i, 0.1 * i, 0, 0]);
  for (let i = 0; i < 20; ++i) gt.push([30 + i, 2, 0, 0.1 * i]);
  writeTum(path.join(OUT, 'gt.txt'), gt);
  // Two "maps", each in its own scale and origin.
  writeTum(path.join(OUT, 'a.txt'), gt.slice(0, 20).map(([t, x, y, z]) => [t, 3 * x + 1, 3 * y, 3 * z]));
  writeTum(path.join(OUT, 'b.txt'), gt.slice(20).map(([t, x, y, z]) => [t, 0.5 * x - 4, 0.5 * y, 0.5 * z + 2]));
  const r = run('egoexo-eval', ['ate', path.join(OUT, 'gt.txt'), path.join(OUT, 'a.txt'), path.join(OUT, 'b.txt'),
    '--split-gaps', '5', '--json']);
  assert.equal(r.status, 0, r.stderr);
  const j = JSON.parse(r.stdout);
  assert.equal(j.stretches.length, 2);
  assert.equal(j.matched, 40);
  assert.ok(j.rmse < 1e-6, `rmse ${j.rmse}`);
  assert.ok(Math.abs(j.stretches[0].scale - 1 / 3) < 1e-6, `scale ${j.stretches[0].scale}`);
  assert.ok(Math.abs(j.stretches[1].scale - 2) < 1e-6, `scale ${j.stretches[1].scale}`);
  assert.ok(Math.abs(j.gt_path_length - 3.8) < 1e-6, `length ${j.gt_path_length}`);
  assert.match(j.stretches[1].estimate, /b\.txt$/);
  // Without cutting, one alignment cannot fit both maps: a clear refusal for several estimates.
  const both = run('egoexo-eval', ['ate', path.join(OUT, 'gt.txt'), path.join(OUT, 'a.txt'), path.join(OUT, 'b.txt')]);
  assert.equal(both.status, 2);
  assert.match(both.stderr, /several estimates are for 'ate \.\.\. --split-gaps S'/);
  const minPoses = run('egoexo-eval', ['ate', path.join(OUT, 'gt.txt'), path.join(OUT, 'a.txt'), '--min-poses', '5']);
  assert.equal(minPoses.status, 2);
  assert.match(minPoses.stderr, /--min-poses is for --split-gaps S/);
  // No stretch has enough poses: said, and a non-zero status.
  const few = run('egoexo-eval', ['ate', path.join(OUT, 'gt.txt'), path.join(OUT, 'a.txt'), '--split-gaps', '5', '--min-poses', '50']);
  assert.equal(few.status, 3);
  assert.match(few.stderr, /no stretch .* has 50 poses/);
});

test('egoexo-eval --split-gaps on the real SUBVO truth: its stretches between the frame gaps', () => {
  const gt = path.join(DATA, 'subvo', 'groundtruth_positions.txt');
  const r = run('egoexo-eval', ['ate', gt, gt, '--max-dt', '0.5', '--split-gaps', '1.5', '--min-poses', '10', '--json']);
  assert.equal(r.status, 0, r.stderr);
  const j = JSON.parse(r.stdout);
  // 220 frames with 26 gaps > 1.5 s: the stretches of at least 10 frames (counted from rgb.txt).
  const t = fs.readFileSync(path.join(DATA, 'subvo', 'rgb.txt'), 'utf8').split('\n')
    .filter((l) => l && !l.startsWith('#')).map((l) => Number(l.split(' ')[0]));
  let runs = [], n = 1;
  for (let i = 1; i <= t.length; ++i) {
    if (i < t.length && t[i] - t[i - 1] <= 1.5) { ++n; continue; }
    runs.push(n); n = 1;
  }
  const long = runs.filter((x) => x >= 10);
  assert.equal(j.stretches.length, long.length);
  assert.equal(j.matched, long.reduce((a, b) => a + b, 0));
  assert.ok(j.rmse < 1e-9);
});
