// The MAVLink decoder against an independent reader (this file's, in JavaScript, sharing no code
// with telemetry/src): the real ArduSub logs in ../shared/data/ardusub-tlog are walked record by
// record, each frame's CRC-16/MCRF4XX computed with the message's CRC_EXTRA, and the frames of
// the vehicle (system 1) that pass are counted per message. egoexo-telemetry --json must report
// the same counts, the same CRC failures, and the same number of frames from other systems.
import test from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { execFileSync, spawnSync } from 'node:child_process';
import { SOURCE_DIR } from '../lib/server.mjs';
import { CRC_EXTRA, x25 } from '../lib/mavlink.mjs';

const BIN = process.env.EGOEXO_BIN ?? path.resolve('build/bin');
const DATA = path.join(SOURCE_DIR, '..', 'shared', 'data', 'ardusub-tlog');
const OUT = process.env.EGOEXO_TEST_OUTPUT ?? '/tmp';

function countTlog(file, sysid) {
  const buf = fs.readFileSync(file);
  const kept = {};
  let crcFailed = 0, otherSystem = 0, unknown = 0, records = 0;
  for (let at = 0; at + 8 < buf.length;) {
    const v2 = buf[at + 8] === 0xfd;
    assert.ok(v2 || buf[at + 8] === 0xfe, `record at byte ${at} starts with a MAVLink marker`);
    const len = buf[at + 9];
    const header = v2 ? 10 : 6;
    const signed = v2 && (buf[at + 10] & 1);
    const frame = buf.subarray(at + 8, at + 8 + header + len + 2 + (signed ? 13 : 0));
    const msgid = v2 ? frame[7] | (frame[8] << 8) | (frame[9] << 16) : frame[5];
    const sys = v2 ? frame[5] : frame[3];
    records++;
    at += 8 + frame.length;
    if (!(msgid in CRC_EXTRA)) { unknown++; continue; }
    const crc = x25([CRC_EXTRA[msgid]], x25(frame.subarray(1, header + len)));
    if (crc !== (frame[header + len] | (frame[header + len + 1] << 8))) { crcFailed++; continue; }
    if (sys !== sysid) { otherSystem++; continue; }
    kept[msgid] = (kept[msgid] ?? 0) + 1;
  }
  return { kept, crcFailed, otherSystem, unknown, records };
}

for (const name of ['small.tlog', 'static-2023-04-18.tlog']) {
  test(`${name}: egoexo's decoder counts what an independent reader counts`, () => {
    const file = path.join(DATA, name);
    assert.ok(fs.existsSync(file), `${file} is missing (see ../shared/data/README.md)`);
    const ours = JSON.parse(execFileSync(path.join(BIN, 'egoexo-telemetry'), [file, '--json'], { encoding: 'utf8' }));
    const theirs = countTlog(file, 1);
    assert.ok(theirs.records > 30000, `records ${theirs.records}`);
    assert.deepEqual(ours.by_id, Object.fromEntries(Object.entries(theirs.kept).map(([k, v]) => [k, v])));
    assert.equal(ours.dropped.crc_failed, theirs.crcFailed);
    assert.equal(ours.dropped.other_system, theirs.otherSystem);
    assert.equal(ours.dropped.unknown_id, theirs.unknown);
    assert.ok(ours.by_id['30'] > 5000, 'ATTITUDE at about 20 Hz');
  });
}

test('a damaged tlog (a cut, a flipped byte, junk in between) is read past, with the damage counted', () => {
  const good = fs.readFileSync(path.join(DATA, 'small.tlog'));
  const bad = Buffer.concat([good.subarray(0, 100000), Buffer.from('garbage in the middle'),
    good.subarray(100000, 200000), good.subarray(200013)]);
  bad[50000] ^= 0x55;
  const file = path.join(OUT, 'damaged.tlog');
  fs.writeFileSync(file, bad);
  const ours = JSON.parse(execFileSync(path.join(BIN, 'egoexo-telemetry'), [file, '--json'], { encoding: 'utf8' }));
  assert.ok(ours.frames > 1000, `frames ${ours.frames}`);
  assert.ok(ours.dropped.crc_failed + ours.dropped.truncated + ours.dropped.garbage_bytes > 0, JSON.stringify(ours.dropped));
});

test('files that are not telemetry get a message naming them, not a crash', () => {
  for (const [name, bytes, message] of [
    ['empty.tlog', Buffer.alloc(0), /holds no tlog record/],
    ['text.tlog', Buffer.from('hello, this is not MAVLink\n'.repeat(100)), /holds no tlog record/],
    ['columns.csv', Buffer.from('t_s,depth,roll_deg\n0,1,2\n'), /unknown column 'depth'/],
  ]) {
    const file = path.join(OUT, name);
    fs.writeFileSync(file, bytes);
    const r = spawnSync(path.join(BIN, 'egoexo-telemetry'), [file], { encoding: 'utf8' });
    assert.equal(r.status, 2, `${name}: ${r.stderr}`);
    assert.match(r.stderr, message);
    assert.ok(r.stderr.includes(file), `the message names the file: ${r.stderr}`);
  }
});
