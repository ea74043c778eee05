// MCAP export (issue 25): a dive recorded by the real server is converted by egoexo-export and
// read back with an independent reader, npm's @mcap/core (the indexed reader through the summary
// and the message indexes, and the stream reader over every record, CRCs checked), plus this
// file's own CRC-32 of the data section and the summary. The decoded messages are compared with
// the recording's files: the same JPEG bytes, the same poses, the camera's calibration.
// MCAP replay: the exported file replays frame for frame as its folder does; a file written by
// another writer (@mcap/core's) replays; damaged and foreign files are named.
import test from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { execFileSync, spawnSync } from 'node:child_process';
import { McapIndexedReader, McapStreamReader, McapWriter, TempBuffer } from '@mcap/core';
import { SIM_BIN as SIM, SERVER_BIN, EXPORT_BIN, runServer, startServer } from '../lib/server.mjs';
import { connect } from '../lib/client.mjs';
import { replayViews, compareViews } from '../lib/replay_frames.mjs';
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
  // The telemetry the scene had at each frame (live only): the altitude frames.csv has.
  const telemetry = byTopic['/egoexo/telemetry'];
  assert.equal(telemetry.length, frames.length, 'a telemetry message per frame');
  telemetry.forEach((m, i) => {
    const want = frames[i].altitude_m;
    if (typeof want === 'number') assert.ok(Math.abs(m.json.altitude_m - want) < 1e-5, `altitude ${i}: ${m.json.altitude_m} against ${want}`);
    else assert.equal(m.json.altitude_m, null);
    assert.ok('depth_m' in m.json && 'scale' in m.json && 'world_up_source' in m.json);
  });
  assert.ok(telemetry.some((m) => typeof m.json.altitude_m === 'number'), 'some frames have an altitude');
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

test('--replay FILE.mcap serves byte for byte the frames --replay DIR serves', async () => {
  const fromFolder = await replayViews(SERVER_BIN, rec);
  const fromMcap = await replayViews(SERVER_BIN, mcap);
  const lines = [];
  const differ = compareViews(fromFolder, fromMcap, (l) => lines.push(l));
  assert.equal(fromFolder.length, 12);
  assert.equal(differ, 0, lines.join('\n'));
  // The views differ from each other (the comparison is not of blank frames).
  assert.ok(!fromFolder[0].jpeg.equals(fromFolder[1].jpeg) && !fromFolder[2].jpeg.equals(fromFolder[3].jpeg));
});

// An MCAP from another writer: @mcap/core's, chunked, with the recording's JPEGs as
// foxglove.CompressedImage, its vehicle poses as foxglove.FrameTransform world -> base_link (no
// base_link -> camera: the server's mount), its calibration, and a channel it does not read.
async function writeForeignMcap(file, { imageEncoding = 'json' } = {}) {
  const buffer = new TempBuffer();
  const w = new McapWriter({ writable: buffer, useChunks: true, chunkSize: 256 * 1024 });
  await w.start({ profile: '', library: 'mcap-test-writer' });
  const enc = new TextEncoder();
  const schema = (name) => w.registerSchema({ name, encoding: 'jsonschema', data: enc.encode('{"type":"object"}') });
  const image = await w.registerChannel({ topic: '/rov/camera/compressed', schemaId: await schema('foxglove.CompressedImage'), messageEncoding: imageEncoding, metadata: new Map() });
  const calib = await w.registerChannel({ topic: '/rov/camera/calibration', schemaId: await schema('foxglove.CameraCalibration'), messageEncoding: 'json', metadata: new Map() });
  const tf = await w.registerChannel({ topic: '/tf', schemaId: await schema('foxglove.FrameTransform'), messageEncoding: 'json', metadata: new Map() });
  const imuSchema = await w.registerSchema({ name: 'sensor_msgs/msg/Imu', encoding: 'ros2msg', data: enc.encode('float64 x') });
  const imu = await w.registerChannel({ topic: '/imu', schemaId: imuSchema, messageEncoding: 'cdr', metadata: new Map() });
  const meta = JSON.parse(fs.readFileSync(path.join(rec, 'meta.json'), 'utf8')).camera;
  const frames = readFrames(rec);
  const t0 = 1766000000;  // Unix seconds, as another system logs
  const ns = (t) => BigInt(Math.round((t0 + t) * 1e3)) * 1000000n;
  const stamp = (t) => ({ sec: Math.floor(t0 + t), nsec: Math.round(((t0 + t) % 1) * 1e9) });
  let seq = 0;
  const put = (channelId, t, msg) => w.addMessage({ channelId, sequence: seq++, logTime: ns(t), publishTime: ns(t), data: typeof msg === 'string' ? enc.encode(msg) : enc.encode(JSON.stringify(msg)) });
  await put(calib, frames[0].t_s, { timestamp: stamp(frames[0].t_s), frame_id: 'camera', width: meta.width, height: meta.height, distortion_model: 'plumb_bob', D: [meta.k1, meta.k2, meta.p1, meta.p2, meta.k3], K: [meta.fx, 0, meta.cx, 0, meta.fy, meta.cy, 0, 0, 1], R: [1, 0, 0, 0, 1, 0, 0, 0, 1], P: [meta.fx, 0, meta.cx, 0, 0, meta.fy, meta.cy, 0, 0, 0, 1, 0] });
  for (const f of frames) {
    if (f.pose_valid === 1)
      await put(tf, f.t_s, { timestamp: stamp(f.t_s), parent_frame_id: 'world', child_frame_id: 'base_link', translation: { x: f.body_tx, y: f.body_ty, z: f.body_tz }, rotation: { x: f.body_qx, y: f.body_qy, z: f.body_qz, w: f.body_qw } });
    await put(image, f.t_s, { timestamp: stamp(f.t_s), frame_id: 'camera', format: 'jpeg', data: fs.readFileSync(path.join(rec, f.file)).toString('base64') });
    await put(imu, f.t_s, 'not json at all');
  }
  await w.end();
  fs.writeFileSync(file, buffer.get());
  return frames;
}

test('--replay of an MCAP another writer made (@mcap/core): its frames and poses replay; unread channels are named', async () => {
  const file = path.join(OUT, 'mcap-foreign.mcap');
  fs.rmSync(`${file}.bookmarks.json`, { force: true });
  const frames = await writeForeignMcap(file);
  process.env.EGOEXO_PILOT_TOKEN = 'mcap-test-pilot-token';
  const server = await startServer(['--port', '0', '--replay', file]);
  try {
    assert.match(server.stderr(), /skipped channels this server does not read: \/imu \(sensor_msgs\/msg\/Imu, cdr\)/);
    const c = await connect(server.wsUrl, 'pilot', 'mcap-test-pilot-token');
    const first = await c.waitText('scene', { timeoutMs: 10000 });
    const duration = frames.at(-1).t_s - frames[0].t_s;
    assert.ok(Math.abs(first.playback.duration_s - duration) < 1e-3, `${first.playback.duration_s} s against ${duration}`);
    // Paused half way: the vehicle is where frames.csv has it at that frame.
    c.send(JSON.stringify({ type: 'playback', action: 'pause' }));
    const i = frames.findIndex((f, k) => k > FRAMES / 2 && f.pose_valid === 1);
    const t = frames[i].t_s - frames[0].t_s;
    c.send(JSON.stringify({ type: 'playback', action: 'seek', t }));
    const at = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.playback && !m.playback.playing && Math.abs(m.playback.t_s - t) < 1e-6 && m.rov_pose), 'the seek', 10000);
    const p = at.rov_pose.position;
    assert.ok(Math.hypot(p[0] - frames[i].body_tx, p[1] - frames[i].body_ty, p[2] - frames[i].body_tz) < 1e-6, `${p} against frame ${i}`);
    assert.equal(at.tracking_state, 'external');
    // The camera view: a JPEG of the recording's size.
    c.send(JSON.stringify({ type: 'view', seq: 1, mode: 'ego' }));
    const frame = await c.waitFor(() => c.frames.find((f) => f.header.seq === 1), 'a camera frame', 10000);
    assert.ok(frame.jpeg.length > 1000);
    c.close();
  } finally {
    await server.stop();
  }
});

test('--replay names a damaged or foreign MCAP: cut off (replays what is whole), a bad CRC, another encoding, no calibration', async () => {
  const bytes = fs.readFileSync(mcap);
  // Cut off two thirds in, as a crash leaves a live MCAP: the complete chunks replay, said so.
  const cut = path.join(OUT, 'mcap-cut.mcap');
  fs.writeFileSync(cut, bytes.subarray(0, Math.floor(bytes.length * 2 / 3)));
  const server = await startServer(['--port', '0', '--replay', cut]);
  try {
    await new Promise((r) => setTimeout(r, 200));
    assert.match(server.stderr(), /mcap-cut\.mcap: the (file ends|record at byte \d+ runs past the end).*cut off.*replaying its (\d+) complete frames/);
    const n = Number(server.stderr().match(/replaying its (\d+) complete frames/)[1]);
    assert.ok(n > 10 && n < FRAMES, `${n} frames`);
  } finally {
    await server.stop();
  }
  // One byte of one JPEG changed inside a chunk: the chunk's CRC names the damage.
  const bad = path.join(OUT, 'mcap-badcrc.mcap');
  const damaged = Buffer.from(bytes);
  const at = damaged.indexOf('"data":"', 2000) + 100;
  damaged[at] = damaged[at] === 0x41 ? 0x42 : 0x41;
  fs.writeFileSync(bad, damaged);
  const crc = await runServer(['--port', '0', '--replay', bad]);
  assert.equal(crc.code, 2, crc.stderr);
  assert.match(crc.stderr, /mcap-badcrc\.mcap: byte \d+: a chunk fails its CRC-32 \(stored [0-9a-f]{8}, computed [0-9a-f]{8}\)/);
  // The camera channel in another encoding.
  const proto = path.join(OUT, 'mcap-protobuf.mcap');
  await writeForeignMcap(proto, { imageEncoding: 'protobuf' });
  const enc = await runServer(['--port', '0', '--replay', proto]);
  assert.equal(enc.code, 2, enc.stderr);
  assert.match(enc.stderr, /channel \/rov\/camera\/compressed \(foxglove\.CompressedImage\) is 'protobuf' encoded; this server reads JSON-encoded channels/);
  // Not an MCAP at all, and an MCAP with frames but no calibration.
  const csv = path.join(OUT, 'mcap-not.mcap');
  fs.copyFileSync(path.join(rec, 'frames.csv'), csv);
  const not = await runServer(['--port', '0', '--replay', csv]);
  assert.equal(not.code, 2);
  assert.match(not.stderr, /mcap-not\.mcap is not an MCAP file/);
  const buffer = new TempBuffer();
  const w = new McapWriter({ writable: buffer });
  await w.start({ profile: '', library: 'test' });
  const ch = await w.registerChannel({ topic: '/camera/image', schemaId: await w.registerSchema({ name: 'foxglove.CompressedImage', encoding: 'jsonschema', data: new Uint8Array() }), messageEncoding: 'json', metadata: new Map() });
  const jpeg = fs.readFileSync(path.join(rec, readFrames(rec)[0].file)).toString('base64');
  await w.addMessage({ channelId: ch, sequence: 0, logTime: 1n, publishTime: 1n, data: new TextEncoder().encode(JSON.stringify({ format: 'jpeg', data: jpeg })) });
  await w.end();
  const nocal = path.join(OUT, 'mcap-nocal.mcap');
  fs.writeFileSync(nocal, buffer.get());
  const none = await runServer(['--port', '0', '--replay', nocal]);
  assert.equal(none.code, 2);
  assert.match(none.stderr, /mcap-nocal\.mcap has no foxglove\.CameraCalibration message/);
});

test('--poses whose times miss every image is named (no silent dive without views)', async () => {
  // The dive's true trajectory shifted by 1000 s: another clock.
  const shifted = path.join(OUT, 'mcap-shifted-poses.txt');
  const truth = fs.readFileSync(path.join(dive, 'groundtruth.txt'), 'utf8').trim().split('\n').filter((l) => !l.startsWith('#'));
  fs.writeFileSync(shifted, truth.map((l) => { const v = l.split(/\s+/); v[0] = String(Number(v[0]) + 1000); return v.join(' '); }).join('\n') + '\n');
  const server = await startServer(['--port', '0', '--images', path.join(dive, 'rgb.txt'), '--calib', path.join(dive, 'calib.yaml'), '--poses', shifted]);
  try {
    const c = await connect(server.wsUrl);
    await c.waitFor(() => /none of the first 10 frames/.test(server.stderr()), 'the message', 20000);
    c.close();
    assert.match(server.stderr(), /--poses .*mcap-shifted-poses\.txt covers t = 100\d\.\d+ to 10\d\d\.\d+ s, but none of the first 10 frames \(t = \d+\.\d+ to \d+\.\d+ s\)/);
  } finally {
    await server.stop();
  }
});
