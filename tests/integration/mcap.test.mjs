// MCAP export (issue 25): a dive recorded by the real server is converted by egoexo-export and
// read back with an independent reader, npm's @mcap/core (the indexed reader through the summary
// and the message indexes, and the stream reader over every record, CRCs checked), plus this
// file's own CRC-32 of the data section and the summary. The decoded messages are compared with
// the recording's files: the same JPEG bytes, the same poses, the camera's calibration.
import test from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { execFileSync, spawnSync } from 'node:child_process';
import { McapIndexedReader, McapStreamReader } from '@mcap/core';
import { SIM_BIN as SIM, EXPORT_BIN, runServer } from '../lib/server.mjs';
import { recordInput, readFrames } from '../lib/recording.mjs';

const OUT = process.env.EGOEXO_TEST_OUTPUT ?? '/tmp';
const dive = path.join(OUT, 'mcap-dive');
const rec = path.join(OUT, 'mcap-rec');
const mcap = path.join(OUT, 'mcap-dive.mcap');
const FRAMES = 90;

test.before(async () => {
  for (const p of [dive, rec, mcap]) fs.rmSync(p, { recursive: true, force: true });
  execFileSync(SIM, ['--path', 'lawnmower', '--frames', String(FRAMES), '--out', dive], { stdio: 'ignore' });
  await recordInput(dive, rec);
});

// CRC-32 (IEEE), written here: the check does not trust the writer's.
const CRC_TABLE = Array.from({ length: 256 }, (_, n) => {
  let c = n;
  for (let k = 0; k < 8; k++) c = c & 1 ? 0xedb88320 ^ (c >>> 1) : c >>> 1;
  return c >>> 0;
});
function crc32(bytes) {
  let c = 0xffffffff;
  for (const b of bytes) c = CRC_TABLE[(c ^ b) & 0xff] ^ (c >>> 8);
  return (c ^ 0xffffffff) >>> 0;
}

// Every message of an MCAP file by topic, through @mcap/core's indexed reader (CRCs checked).
async function readByTopic(bytes) {
  const reader = await McapIndexedReader.Initialize({ readable: readable(bytes) });
  const topics = new Map([...reader.channelsById.values()].map((c) => [c.id, c.topic]));
  const byTopic = {};
  for await (const m of reader.readMessages({ validateCrcs: true }))
    (byTopic[topics.get(m.channelId)] ??= []).push({ t: m.logTime, json: JSON.parse(new TextDecoder().decode(m.data)) });
  return { reader, byTopic };
}

const readable = (bytes) => ({
  size: async () => BigInt(bytes.length),
  read: async (offset, length) => bytes.subarray(Number(offset), Number(offset + length)),
});

test('egoexo-export writes an MCAP that @mcap/core reads whole: indexes, CRCs, every frame and pose as recorded', async () => {
  const t0 = Date.now();
  const run = spawnSync(EXPORT_BIN, [rec, '--mcap', mcap], { encoding: 'utf8' });
  assert.equal(run.status, 0, run.stderr);
  assert.match(run.stdout, new RegExp(`wrote .*: ${FRAMES} frames`));
  assert.ok(!fs.existsSync(`${mcap}.partial`), 'no partial file left');
  const bytes = new Uint8Array(fs.readFileSync(mcap));
  console.log(`# export: ${bytes.length} bytes in ${Date.now() - t0} ms`);

  // Every record in order, chunk CRCs checked by the stream reader.
  const stream = new McapStreamReader({ validateCrcs: true, includeChunks: true });
  stream.append(bytes);
  const counts = {};
  let header, dataEnd, footer;
  for (let r; (r = stream.nextRecord());) {
    counts[r.type] = (counts[r.type] ?? 0) + 1;
    if (r.type === 'Header') header = r;
    if (r.type === 'DataEnd') dataEnd = r;
    if (r.type === 'Footer') footer = r;
  }
  assert.ok(stream.done(), 'the stream reader reached the end');
  assert.equal(header.library, 'egoexo');
  assert.ok(counts.Chunk >= 1 && counts.MessageIndex >= counts.Chunk, JSON.stringify(counts));
  assert.ok(counts.ChunkIndex === counts.Chunk && counts.Statistics === 1 && counts.SummaryOffset >= 4, JSON.stringify(counts));

  // The data section's and the summary's CRCs, computed here.
  const reader = await McapIndexedReader.Initialize({ readable: readable(bytes) });
  const dataEndOffset = Number(reader.dataEndOffset);
  assert.equal(crc32(bytes.subarray(0, dataEndOffset)), dataEnd.dataSectionCrc, 'data section CRC');
  const summaryStart = Number(footer.summaryStart);
  const footerOffset = bytes.length - 8 - (1 + 8 + 8 + 8 + 4);
  assert.equal(crc32(bytes.subarray(summaryStart, footerOffset + 1 + 8 + 8 + 8)), footer.summaryCrc, 'summary CRC');

  const topics = new Map([...reader.channelsById.values()].map((c) => [c.id, c.topic]));
  const schemas = new Map([...reader.channelsById.values()].map((c) => [c.topic, reader.schemasById.get(c.schemaId).name]));
  assert.equal(schemas.get('/camera/image'), 'foxglove.CompressedImage');
  assert.equal(schemas.get('/tf'), 'foxglove.FrameTransform');
  assert.equal(schemas.get('/ground/tiles'), 'foxglove.SceneUpdate');
  assert.equal(schemas.get('/camera/calibration'), 'foxglove.CameraCalibration');

  const byTopic = {};
  let last = -1n, n = 0;
  for await (const m of reader.readMessages({ validateCrcs: true })) {
    assert.ok(m.logTime >= last, 'messages come in log-time order');
    last = m.logTime;
    n++;
    (byTopic[topics.get(m.channelId)] ??= []).push({ t: m.logTime, json: JSON.parse(new TextDecoder().decode(m.data)) });
  }
  assert.equal(BigInt(n), reader.statistics.messageCount);

  // The frames: the recorded JPEGs, byte for byte, at their times; the poses of frames.csv.
  const frames = readFrames(rec);
  assert.equal(frames.length, FRAMES);
  const images = byTopic['/camera/image'];
  assert.equal(images.length, FRAMES);
  images.forEach((img, i) => {
    assert.equal(img.json.format, 'jpeg');
    assert.ok(Buffer.from(img.json.data, 'base64').equals(fs.readFileSync(path.join(rec, frames[i].file))), `frame ${i}: the same JPEG`);
    assert.equal(Number(img.t) / 1e9, Math.round(frames[i].t_s * 1e9) / 1e9);
  });
  const posed = frames.filter((f) => f.pose_valid === 1);
  assert.ok(posed.length > FRAMES / 2, `${posed.length} frames with a pose`);
  const poses = byTopic['/vehicle/pose'];
  assert.equal(poses.length, posed.length);
  poses.forEach((p, i) => {
    const q = p.json.pose.position;
    assert.ok(Math.hypot(q.x - posed[i].body_tx, q.y - posed[i].body_ty, q.z - posed[i].body_tz) < 1e-9, `pose ${i}`);
  });
  assert.equal(byTopic['/tf'].length, 2 * posed.length);
  const tfChildren = new Set(byTopic['/tf'].map((m) => `${m.json.parent_frame_id}->${m.json.child_frame_id}`));
  assert.deepEqual([...tfChildren].sort(), ['base_link->camera', 'world->base_link']);

  // The calibration is the recording's camera.
  const meta = JSON.parse(fs.readFileSync(path.join(rec, 'meta.json'), 'utf8'));
  const cal = byTopic['/camera/calibration'][0].json;
  assert.equal(cal.width, meta.camera.width);
  assert.equal(cal.K[0], meta.camera.fx);
  assert.equal(cal.K[4], meta.camera.fy);

  // The ground: one entity per tile, a triangle list with a colour per vertex.
  const tiles = byTopic['/ground/tiles'] ?? [];
  const plys = fs.readdirSync(path.join(rec, 'ground')).filter((f) => f.endsWith('.ply'));
  assert.ok(plys.length > 0);
  assert.equal(tiles.length, plys.length);
  for (const t of tiles) {
    const tri = t.json.entities[0].triangles[0];
    assert.equal(t.json.entities[0].frame_id, 'world');
    assert.ok(tri.points.length > 0 && tri.points.length === tri.colors.length && tri.indices.length % 3 === 0);
  }
  assert.ok((byTopic['/egoexo/ground_metrics'] ?? []).length > 0, 'ground metrics');
  assert.ok((byTopic['/egoexo/tracking'] ?? []).length >= 1, 'tracking states');

  // Seeking by time through the chunk indexes lands at or after the time asked.
  const mid = images[Math.floor(FRAMES / 2)].t;
  const first = await reader.readMessages({ topics: ['/camera/image'], startTime: mid }).next();
  assert.equal(first.value.logTime, mid);
});

test('egoexo-export: an existing output is never overwritten, a bad recording is named, nothing half written is left', () => {
  const before = fs.statSync(mcap).size;
  const again = spawnSync(EXPORT_BIN, [rec, '--mcap', mcap], { encoding: 'utf8' });
  assert.equal(again.status, 2);
  assert.match(again.stderr, /exists/);
  assert.equal(fs.statSync(mcap).size, before);
  const other = path.join(OUT, 'mcap-none.mcap');
  fs.rmSync(other, { force: true });
  const bad = spawnSync(EXPORT_BIN, [dive, '--mcap', other], { encoding: 'utf8' });
  assert.equal(bad.status, 2);
  assert.match(bad.stderr, /meta\.json/);
  assert.ok(!fs.existsSync(other) && !fs.existsSync(`${other}.partial`));
  const noOut = spawnSync(EXPORT_BIN, [rec], { encoding: 'utf8' });
  assert.equal(noOut.status, 2);
  assert.match(noOut.stderr, /--mcap/);
});

test('--record-mcap writes the same dive live beside the folder: the frames and poses the folder has', async () => {
  const rec2 = path.join(OUT, 'mcap-rec-live');
  const live = path.join(OUT, 'mcap-live.mcap');
  for (const p of [rec2, live]) fs.rmSync(p, { recursive: true, force: true });
  await recordInput(dive, rec2, ['--record-mcap', live]);
  const { reader, byTopic } = await readByTopic(new Uint8Array(fs.readFileSync(live)));
  assert.ok(reader.statistics.messageCount > 0n && reader.chunkIndexes.length >= 1);
  const frames = readFrames(rec2);
  const images = byTopic['/camera/image'];
  assert.equal(images.length, frames.length, 'every recorded frame, once');
  images.forEach((img, i) => {
    assert.ok(Buffer.from(img.json.data, 'base64').equals(fs.readFileSync(path.join(rec2, frames[i].file))), `frame ${i}: the same JPEG`);
  });
  const posed = frames.filter((f) => f.pose_valid === 1);
  const poses = byTopic['/vehicle/pose'];
  assert.equal(poses.length, posed.length);
  poses.forEach((p, i) => {
    const q = p.json.pose.position;
    assert.ok(Math.hypot(q.x - posed[i].body_tx, q.y - posed[i].body_ty, q.z - posed[i].body_tz) < 1e-6, `pose ${i}`);
  });
  // Live, a tile is sent at each change (the export sends each one once, its last state).
  const ids = new Set((byTopic['/ground/tiles'] ?? []).flatMap((m) => m.json.entities.map((e) => e.id)));
  const plys = fs.readdirSync(path.join(rec2, 'ground')).filter((f) => f.endsWith('.ply'));
  assert.equal(ids.size, plys.length, `${[...ids]} against ${plys}`);
  assert.equal(byTopic['/egoexo/ground_metrics'].length, fs.readFileSync(path.join(rec2, 'ground.csv'), 'utf8').trim().split('\n').length - 1);
  // Never overwritten; only beside a folder.
  fs.rmSync(path.join(OUT, 'mcap-rec-again'), { recursive: true, force: true });
  const twice = await runServer(['--images', path.join(dive, 'rgb.txt'), '--calib', path.join(dive, 'calib.yaml'), '--record', path.join(OUT, 'mcap-rec-again'), '--record-mcap', live]);
  assert.equal(twice.code, 2);
  assert.match(twice.stderr, /--record-mcap: cannot create .*mcap-live\.mcap/);
  assert.ok(!fs.existsSync(path.join(OUT, 'mcap-rec-again')), 'no folder made for a refused start');
  const lone = await runServer(['--demo', '--record-mcap', path.join(OUT, 'mcap-alone.mcap')]);
  assert.equal(lone.code, 2);
  assert.match(lone.stderr, /give --record DIR too/);
  assert.ok(!fs.existsSync(path.join(OUT, 'mcap-alone.mcap')));
});
