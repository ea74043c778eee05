// Recording and replay (issue 9): a dive served from files is recorded (--record), then replayed
// (--replay) with the same poses; a pilot seeks and lands on the right frame; a recording cut
// off by SIGKILL replays what it had written; bad recordings get clear messages (a real server,
// real WebSocket clients).
import test from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { execFileSync } from 'node:child_process';
import Ajv from 'ajv';
import { startServer, runServer, SOURCE_DIR, SIM_BIN as SIM } from '../lib/server.mjs';
import { connect, decodeJpeg } from '../lib/client.mjs';
import { recordInput, readFrames } from '../lib/recording.mjs';

const OUT = process.env.EGOEXO_TEST_OUTPUT ?? '/tmp';
const PILOT_TOKEN = 'record-test-pilot';
const schema = JSON.parse(fs.readFileSync(path.join(SOURCE_DIR, 'proto', 'schema', 'scene.schema.json'), 'utf8'));
const validateScene = new Ajv({ allErrors: true, strict: false }).compile(schema);

const dive = path.join(OUT, 'record-dive');
const rec = path.join(OUT, 'record-rec');
test.before(() => {
  process.env.EGOEXO_PILOT_TOKEN = PILOT_TOKEN;
  fs.rmSync(dive, { recursive: true, force: true });
  fs.rmSync(rec, { recursive: true, force: true });
  execFileSync(SIM, ['--path', 'lawnmower', '--frames', '120', '--out', dive], { stdio: 'ignore' });
});

const pilot = (url) => connect(url, 'pilot', PILOT_TOKEN);

test('record a dive, replay it: same poses, seeks land on the right frame', async () => {
  await recordInput(dive, rec);
  const meta = JSON.parse(fs.readFileSync(path.join(rec, 'meta.json'), 'utf8'));
  assert.equal(meta.format, 'egoexo-recording');
  assert.equal(meta.version, 1);
  assert.equal(meta.camera.width, 640);
  const frames = readFrames(rec);
  assert.equal(frames.length, 120, 'every frame recorded');
  for (const f of frames) assert.ok(fs.existsSync(path.join(rec, f.file)), f.file);
  assert.ok(fs.readdirSync(path.join(rec, 'ground')).some((n) => n.endsWith('.ply')), 'ground tiles recorded');
  // The SLAM map: its keyframes (TUM) and points (PLY with colour and observations).
  const keyframes = fs.readFileSync(path.join(rec, 'keyframes.txt'), 'utf8').trim().split('\n').filter((l) => !l.startsWith('#'));
  assert.ok(keyframes.length >= 5, `${keyframes.length} keyframes`);
  const ply = fs.readFileSync(path.join(rec, 'map.ply'), 'utf8');
  const points = Number(ply.match(/element vertex (\d+)/)[1]);
  assert.ok(points > 200, `${points} map points`);
  assert.match(ply, /property int observations/);
  const tracked = frames.filter((f) => f.pose_valid === 1);
  assert.ok(tracked.length > 100, `${tracked.length} frames with a pose`);

  const replay = await startServer(['--port', '0', '--replay', rec]);
  try {
    const p = await pilot(replay.wsUrl);
    const first = await p.waitText('scene', { timeoutMs: 10000 });
    assert.ok(first.playback && first.playback.duration_s > 3, JSON.stringify(first.playback));
    assert.ok(validateScene(first), JSON.stringify(validateScene.errors));
    // Pause, seek to frame 80: the scene shows that frame's recorded pose, the camera view its
    // recorded JPEG (byte for byte).
    const target = tracked.find((f) => f.number === 80) ?? tracked.at(-20);
    const t = target.t_s - frames[0].t_s;
    p.send(JSON.stringify({ type: 'playback', action: 'pause' }));
    p.send(JSON.stringify({ type: 'playback', action: 'seek', t }));
    const at = await p.waitFor(() => p.texts.find((m) => m.type === 'scene' && m.playback && !m.playback.playing && Math.abs(m.playback.t_s - t) < 1e-6), 'the seek', 10000);
    const pos = at.rov_pose.position;
    assert.ok(Math.hypot(pos[0] - target.body_tx, pos[1] - target.body_ty, pos[2] - target.body_tz) < 1e-6,
      `replayed ${pos} recorded ${[target.body_tx, target.body_ty, target.body_tz]}`);
    if (typeof target.altitude_m === 'number') {
      assert.ok(Math.abs(at.altitude_m - target.altitude_m) < 1e-5, `altitude ${at.altitude_m} recorded ${target.altitude_m}`);
      assert.equal(at.altitude_source, target.altitude_source);
    }
    assert.ok(frames.some((f) => typeof f.altitude_m === 'number'), 'altitudes recorded');
    p.send(JSON.stringify({ type: 'view', seq: 1, mode: 'ego' }));
    const ego = await p.waitFrame(1, 10000);
    assert.ok(Buffer.from(ego.jpeg).equals(fs.readFileSync(path.join(rec, target.file))), 'the seeked frame is the recorded one');
    // The orbit and trailing views render on the replayed scene too.
    p.send(JSON.stringify({ type: 'view', seq: 2, mode: 'eob', f: 20 }));
    assert.equal(decodeJpeg((await p.waitFrame(2, 10000)).jpeg).width, 640);
    p.send(JSON.stringify({ type: 'view', seq: 3, mode: 'orbit', width: 320, height: 240 }));
    assert.equal(decodeJpeg((await p.waitFrame(3, 10000)).jpeg).width, 320);
    // Paused, with the view unchanged, nothing is rendered or sent again once its full-quality
    // still has come (scene messages go on): a paused class is not re-rendered at 30 Hz.
    const orbitFrames = () => p.frames.filter((f) => f.header.seq === 3).length;
    await new Promise((r) => setTimeout(r, 600));
    const still = orbitFrames();
    const scenesBefore = p.texts.filter((m) => m.type === 'scene').length;
    await new Promise((r) => setTimeout(r, 1500));
    assert.equal(orbitFrames(), still, `${orbitFrames() - still} frames of an unchanged paused view in 1.5 s`);
    assert.ok(p.texts.filter((m) => m.type === 'scene').length > scenesBefore, 'scene messages stopped');
    // Every client sees the same dive time: an observer joining now sees the paused time.
    const o = await connect(replay.wsUrl);
    const seen = await o.waitFor(() => o.texts.find((m) => m.type === 'scene' && m.playback), 'a scene', 5000);
    assert.ok(Math.abs(seen.playback.t_s - t) < 1e-6);
    // The ground grows in the replay as it did live: fewer tiles early than at the end.
    p.send(JSON.stringify({ type: 'playback', action: 'seek', t: 0 }));
    const early = await p.waitFor(() => p.texts.find((m) => m.type === 'scene' && m.playback && m.playback.t_s === 0 && !m.playback.playing), 'the start', 10000);
    await p.waitFor(() => orbitFrames() > still, 'the orbit view redrawn after a seek while paused', 5000);
    const duration = early.playback.duration_s;
    p.send(JSON.stringify({ type: 'playback', action: 'seek', t: duration }));
    const late = await p.waitFor(() => p.texts.find((m) => m.type === 'scene' && m.playback && Math.abs(m.playback.t_s - duration) < 1e-9), 'the end', 10000);
    const tilesEarly = early.ground?.tiles ?? 0;
    assert.ok(late.ground.tiles > tilesEarly, `tiles at the start ${tilesEarly}, at the end ${late.ground.tiles}`);
    assert.equal(late.ground.tiles, fs.readdirSync(path.join(rec, 'ground')).filter((n) => n.endsWith('.ply')).length);
    // The ground's metrics are replayed as they were live (issue 23): the last keyframe's at the
    // end, and fewer keyframes at the start.
    const rows = fs.readFileSync(path.join(rec, 'ground.csv'), 'utf8').trim().split('\n').slice(1).map((l) => l.split(','));
    const keyframes = new Map(rows.map((r) => [r[0], r]));
    assert.ok(keyframes.size >= 3, `${keyframes.size} ground keyframes recorded`);
    assert.equal(late.ground.keyframes, keyframes.size);
    const last = [...keyframes.values()].at(-1);
    assert.ok(Math.abs(late.ground.metrics.inlier_fraction - Number(last[7])) < 1e-6, `${late.ground.metrics.inlier_fraction} vs ${last[7]}`);
    assert.equal(late.ground.metrics.success, last[5] === '1');
    assert.ok((early.ground?.keyframes ?? 0) < keyframes.size, 'fewer keyframes at the start');
    assert.ok(late.ground.summary.success_rate > 0, JSON.stringify(late.ground.summary));
    // Observers may not control it; a seek past the end is refused with a reason.
    o.send(JSON.stringify({ type: 'playback', action: 'play' }));
    const denied = await o.waitText('error', { timeoutMs: 5000 });
    assert.equal(denied.code, 'not_allowed');
    p.send(JSON.stringify({ type: 'playback', action: 'seek', t: 1e6 }));
    const refused = await p.waitText('error', { timeoutMs: 5000 });
    assert.match(refused.message, /the recording lasts/);
    // Play at 4x: dive time runs four times as fast as the wall clock.
    p.send(JSON.stringify({ type: 'playback', action: 'seek', t: 0 }));
    p.send(JSON.stringify({ type: 'playback', action: 'speed', speed: 4 }));
    p.send(JSON.stringify({ type: 'playback', action: 'play' }));
    const a = await p.waitFor(() => p.texts.find((m) => m.type === 'scene' && m.playback?.playing && m.playback.speed === 4), 'playing at 4x', 5000);
    const wall0 = Date.now();
    const b = await p.waitFor(() => p.texts.find((m) => m.type === 'scene' && m.playback?.playing && m.playback.t_s > a.playback.t_s + 1.5), 'time passing', 5000);
    const rate = (b.playback.t_s - a.playback.t_s) / ((Date.now() - wall0) / 1000);
    assert.ok(rate > 2.5 && rate < 6, `dive seconds per wall second ${rate}`);
    // Paused mid-play, the view is drawn as a seek to that instant draws it (the path up to that
    // very frame), then not again.
    p.send(JSON.stringify({ type: 'playback', action: 'pause' }));
    const paused = await p.waitFor(() => p.texts.find((m) => m.type === 'scene' && m.playback && !m.playback.playing && m.version > b.version), 'paused', 5000);
    await new Promise((r) => setTimeout(r, 600));
    const afterPause = orbitFrames();
    const pausedJpeg = Buffer.from(p.frames.filter((f) => f.header.seq === 3).at(-1).jpeg);
    await new Promise((r) => setTimeout(r, 1000));
    assert.equal(orbitFrames(), afterPause, 'frames of an unchanged view after pausing mid-play');
    p.send(JSON.stringify({ type: 'playback', action: 'seek', t: paused.playback.t_s }));
    await p.waitFor(() => orbitFrames() > afterPause, 'the view after a seek to the paused instant', 5000);
    await new Promise((r) => setTimeout(r, 600));
    const seekedJpeg = Buffer.from(p.frames.filter((f) => f.header.seq === 3).at(-1).jpeg);
    assert.ok(seekedJpeg.equals(pausedJpeg), 'paused mid-play and seeked to the same instant: the same picture');
    p.close();
    o.close();
  } finally {
    await replay.stop();
  }
});

test('a class in a replay: one clock for every student, who paused it, bookmarks kept in the recording', async () => {
  // `rec` was made by the first test; a copy, so that its bookmarks stay this test's own.
  const dir = path.join(OUT, 'record-class');
  fs.rmSync(dir, { recursive: true, force: true });
  fs.cpSync(rec, dir, { recursive: true });
  process.env.EGOEXO_TRAINER_TOKEN = 'record-test-trainer-token';
  const scenes = (c, since) => c.texts.filter((m) => m.type === 'scene' && m.version > since);
  const newest = (c) => c.texts.filter((m) => m.type === 'scene').at(-1)?.version ?? 0;
  let replay = await startServer(['--port', '0', '--replay', dir]);
  try {
    const trainer = await connect(replay.wsUrl, 'trainer', 'record-test-trainer-token');
    const students = [];
    for (let i = 0; i < 5; ++i) students.push(await connect(replay.wsUrl));
    const everyone = [trainer, ...students];
    // Every student sees the trainer's pause, and who it was.
    let since = Math.max(...everyone.map(newest));
    trainer.send(JSON.stringify({ type: 'playback', action: 'pause' }));
    for (const c of everyone) {
      const m = await c.waitFor(() => scenes(c, since).find((s) => s.playback && !s.playback.playing), 'paused', 5000);
      assert.equal(m.playback.by, 'trainer test');
      assert.equal(m.playback.action, 'pause');
    }
    // A seek moves every student's clock.
    since = Math.max(...everyone.map(newest));
    trainer.send(JSON.stringify({ type: 'playback', action: 'seek', t: 2 }));
    for (const c of students) {
      const m = await c.waitFor(() => scenes(c, since).find((s) => s.playback && s.playback.t_s === 2), 'the seek', 5000);
      assert.equal(m.dive_s, 2);
      assert.equal(m.playback.action, 'seek');
    }
    // A bookmark at 3 s reaches everyone, once: later scenes do not repeat the list.
    trainer.send(JSON.stringify({ type: 'playback', action: 'bookmark', t: 3, label: 'over the pipeline' }));
    for (const c of everyone) {
      const m = await c.waitFor(() => c.texts.find((s) => s.type === 'scene' && s.bookmarks?.length === 1), 'the bookmark', 5000);
      assert.deepEqual(m.bookmarks.map(({ t_s, label, by }) => ({ t_s, label, by })), [{ t_s: 3, label: 'over the pipeline', by: 'trainer test' }]);
      assert.equal(validateScene(m), true, JSON.stringify(validateScene.errors));
    }
    await new Promise((r) => setTimeout(r, 500));
    assert.equal(students[0].texts.filter((m) => m.type === 'scene' && m.bookmarks?.length > 0).length, 1, 'bookmarks sent once');
    const id = students[0].texts.find((m) => m.bookmarks?.length > 0).bookmarks[0].id;
    // A jump to it moves everyone there.
    since = Math.max(...everyone.map(newest));
    trainer.send(JSON.stringify({ type: 'playback', action: 'jump', id }));
    for (const c of students) {
      const m = await c.waitFor(() => scenes(c, since).find((s) => s.playback && s.playback.t_s === 3), 'the jump', 5000);
      assert.equal(m.playback.action, 'jump');
    }
    // Students may not set or jump; bad requests get reasons.
    students[1].send(JSON.stringify({ type: 'playback', action: 'bookmark', label: 'mine' }));
    assert.equal((await students[1].waitText('error', { timeoutMs: 5000 })).code, 'not_allowed');
    trainer.send(JSON.stringify({ type: 'playback', action: 'jump', id: 999 }));
    assert.match((await trainer.waitText('error', { timeoutMs: 5000 })).message, /no bookmark 999/);
    trainer.send(JSON.stringify({ type: 'playback', action: 'bookmark', label: 'a\nb' }));
    await trainer.waitFor(() => trainer.texts.filter((m) => m.type === 'error').length === 2, 'a second error', 5000);
    assert.match(trainer.texts.filter((m) => m.type === 'error')[1].message, /printable/);
    for (const c of everyone) c.close();
  } finally {
    await replay.stop();
  }
  // The bookmark is in the recording's folder and comes back with it.
  const file = JSON.parse(fs.readFileSync(path.join(dir, 'bookmarks.json'), 'utf8'));
  assert.equal(file.bookmarks[0].label, 'over the pipeline');
  replay = await startServer(['--port', '0', '--replay', dir]);
  try {
    const late = await connect(replay.wsUrl);
    const m = await late.waitFor(() => late.texts.find((s) => s.type === 'scene' && s.bookmarks), 'the bookmarks', 5000);
    assert.equal(m.bookmarks[0].label, 'over the pipeline');
    late.close();
  } finally {
    await replay.stop();
  }
  // A damaged bookmarks file stops the replay with its name; it is not overwritten.
  fs.writeFileSync(path.join(dir, 'bookmarks.json'), '{"bookmarks": [{"id": 1}]}');
  const bad = await runServer(['--port', '0', '--replay', dir]);
  assert.notEqual(bad.code, 0);
  assert.match(bad.stderr, /bookmarks\.json: bookmark 1: needs an integer 'id', a number 't_s' and a string 'label'/);
  assert.equal(fs.readFileSync(path.join(dir, 'bookmarks.json'), 'utf8'), '{"bookmarks": [{"id": 1}]}');
});

test('REC from a page: a pilot starts and stops a recording, every client sees it, and it replays', async () => {
  const root = path.join(OUT, 'record-from-page');
  fs.rmSync(root, { recursive: true, force: true });
  const live = await startServer(['--demo', '--poses', 'truth', '--port', '0', '--recordings', root]);
  let folder;
  try {
    const p = await pilot(live.wsUrl);
    const o = await connect(live.wsUrl);
    assert.equal(p.texts.find((m) => m.type === 'welcome').can_record, true);
    assert.equal(o.texts.find((m) => m.type === 'welcome').can_record, false);
    assert.equal(o.texts.some((m) => m.type === 'scene' && m.recording), false, 'nothing recorded before REC');
    o.send(JSON.stringify({ type: 'record', action: 'start' }));
    assert.equal((await o.waitText('error', { timeoutMs: 5000 })).code, 'not_allowed');
    p.send(JSON.stringify({ type: 'record', action: 'start' }));
    const rec = await o.waitFor(() => o.texts.find((m) => m.type === 'scene' && m.recording), 'REC seen by the observer', 5000);
    assert.equal(rec.recording.by, 'pilot test');
    assert.equal(rec.recording.state, 'writing');
    assert.equal(validateScene(rec), true, JSON.stringify(validateScene.errors));
    folder = rec.recording.folder;
    assert.match(folder, /^\d{8}-\d{6}$/);
    p.send(JSON.stringify({ type: 'record', action: 'start' }));
    assert.equal((await p.waitText('error', { timeoutMs: 5000 })).code, 'busy');
    const later = await o.waitFor(() => o.texts.find((m) => m.type === 'scene' && m.recording?.elapsed_s > 2 && m.recording.frames_written > 20), 'two seconds recorded', 10000);
    assert.ok(later.recording.elapsed_s < 10, `${later.recording.elapsed_s} s`);
    p.send(JSON.stringify({ type: 'record', action: 'stop' }));
    const stoppedAt = o.texts.length;
    await o.waitFor(() => o.texts.slice(stoppedAt).some((m) => m.type === 'scene' && !m.recording), 'the end of REC', 5000);
    p.close();
    o.close();
  } finally {
    await live.stop();
  }
  // The folder is a recording like --record's: it replays.
  const dir = path.join(root, folder);
  assert.ok(readFrames(dir).length > 20, 'frames kept');
  const replay = await startServer(['--port', '0', '--replay', dir]);
  try {
    const c = await connect(replay.wsUrl);
    const m = await c.waitFor(() => c.texts.find((s) => s.type === 'scene' && s.playback), 'the replay', 5000);
    assert.ok(m.playback.duration_s > 1.5, `${m.playback.duration_s} s`);
    assert.equal(c.texts.find((x) => x.type === 'welcome').can_record, false, 'no REC in a replay');
    c.close();
  } finally {
    await replay.stop();
  }
});

test('a recording is an input too: its camera frames run through our SLAM again', async () => {
  // `rec` was made by the first test (node --test runs a file's tests in order).
  const again = await startServer(['--port', '0', '--images', rec, '--calib', path.join(dive, 'calib.yaml')]);
  try {
    const c = await connect(again.wsUrl);
    const end = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.tracking_state === 'ended'), 'the end of the recording', 60000);
    assert.ok(end.slam && end.slam.keyframes >= 5, JSON.stringify(end.slam));
    assert.ok(c.texts.some((m) => m.type === 'scene' && m.tracking_state === 'tracking'), 'tracked');
    c.close();
  } finally {
    await again.stop();
  }
  assert.match(again.stderr(), /recording .*record-rec \(120 frames\)/);
});

test('a recording cut off by SIGKILL replays what it had written', async () => {
  const killed = path.join(OUT, 'record-killed');
  fs.rmSync(killed, { recursive: true, force: true });
  const live = await startServer(['--demo', '--port', '0', '--record', killed]);
  const csv = path.join(killed, 'frames.csv');
  const lines = () => (fs.existsSync(csv) ? fs.readFileSync(csv, 'utf8').split('\n').length : 0);
  const deadline = Date.now() + 20000;
  while (lines() < 40 && Date.now() < deadline) await new Promise((r) => setTimeout(r, 100));
  const onDisk = readFrames(killed).length;
  live.proc.kill('SIGKILL');
  await new Promise((r) => live.proc.once('exit', r));
  assert.ok(onDisk >= 30, `${onDisk} frames before the kill`);
  const replay = await startServer(['--port', '0', '--replay', killed]);
  try {
    const c = await connect(replay.wsUrl);
    const scene = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.playback), 'a replayed scene', 10000);
    // Everything that was on disk before the kill is replayed (the camera runs at 15 fps).
    assert.ok(scene.playback.duration_s >= (onDisk - 2) / 15, `duration ${scene.playback.duration_s} s for ${onDisk} frames`);
    c.close();
  } finally {
    await replay.stop();
  }
});

test('bad recordings and record folders get clear messages', async () => {
  const empty = path.join(OUT, 'record-empty');
  fs.rmSync(empty, { recursive: true, force: true });
  fs.mkdirSync(empty);
  const none = await runServer(['--port', '0', '--replay', empty]);
  assert.equal(none.code, 2);
  assert.match(none.stderr, /is not a recording: no meta\.json/);
  const future = path.join(OUT, 'record-future');
  fs.rmSync(future, { recursive: true, force: true });
  fs.cpSync(rec, future, { recursive: true });
  const meta = JSON.parse(fs.readFileSync(path.join(future, 'meta.json'), 'utf8'));
  fs.writeFileSync(path.join(future, 'meta.json'), JSON.stringify({ ...meta, version: 2 }));
  const other = await runServer(['--port', '0', '--replay', future]);
  assert.match(other.stderr, /format version 2; this server reads version 1/);
  // A state name the scene schema does not know (a damaged or foreign frames.csv) is refused,
  // naming the line, not passed on to the pages.
  const odd = path.join(OUT, 'record-odd-state');
  fs.rmSync(odd, { recursive: true, force: true });
  fs.cpSync(rec, odd, { recursive: true });
  const lines = fs.readFileSync(path.join(odd, 'frames.csv'), 'utf8').split('\n');
  const cells = lines[2].split(',');
  cells[3] = 'warp_drive';
  lines[2] = cells.join(',');
  fs.writeFileSync(path.join(odd, 'frames.csv'), lines.join('\n'));
  const bad = await runServer(['--port', '0', '--replay', odd]);
  assert.equal(bad.code, 2);
  assert.match(bad.stderr, /frames\.csv line 3 is malformed \(unknown tracking state 'warp_drive'\)/);
  // A recording is untrusted (issue 22): a crafted camera, pose or path is refused at start with
  // a message, where it used to abort the server (SIGABRT) at the first view or leak a file.
  const crafted = (name, edit) => {
    const dir = path.join(OUT, `record-${name}`);
    fs.rmSync(dir, { recursive: true, force: true });
    fs.cpSync(rec, dir, { recursive: true });
    edit(dir);
    return runServer(['--port', '0', '--replay', dir]);
  };
  const editLine3 = (dir, column, value) => {
    const rows = fs.readFileSync(path.join(dir, 'frames.csv'), 'utf8').split('\n');
    const c = rows[2].split(',');
    c[column] = value;
    rows[2] = c.join(',');
    fs.writeFileSync(path.join(dir, 'frames.csv'), rows.join('\n'));
  };
  const zeroWidth = await crafted('zero-width', (dir) => {
    const m = JSON.parse(fs.readFileSync(path.join(dir, 'meta.json'), 'utf8'));
    m.camera.width = 0;
    fs.writeFileSync(path.join(dir, 'meta.json'), JSON.stringify(m));
  });
  assert.equal(zeroWidth.code, 2, zeroWidth.stderr);
  assert.match(zeroWidth.stderr, /camera\.width is 0; it must be within \[16, 8192\]/);
  const nanPose = await crafted('nan-pose', (dir) => editLine3(dir, 5, 'nan'));
  assert.equal(nanPose.code, 2, nanPose.stderr);
  assert.match(nanPose.stderr, /line 3 is malformed \(the camera pose is not finite/);
  const passwd = await crafted('passwd', (dir) => editLine3(dir, 4, '/etc/passwd'));
  assert.equal(passwd.code, 2, passwd.stderr);
  assert.match(passwd.stderr, /line 3 is malformed \('\/etc\/passwd' is an absolute path\)/);
  const full = await runServer(['--demo', '--port', '0', '--record', rec]);
  assert.equal(full.code, 2);
  assert.match(full.stderr, /exists and is not an empty folder/);
});

test('a disk that refuses writes stops the recording with one line, tells the clients, and it resumes cleanly', async () => {
  // A file size limit of 1 KiB (soft, so that it can be lifted from outside) makes every JPEG
  // write fail as a full disk would (EFBIG; the server ignores SIGXFSZ). Before issue 22 this
  // printed a line per frame, left empty JPEGs and .tmp files, and told no client.
  const dir = path.join(OUT, 'record-full-disk');
  fs.rmSync(dir, { recursive: true, force: true });
  const server = await startServer(['--demo', '--poses', 'truth', '--port', '0', '--record', dir],
    { wrapper: ['bash', '-c', 'ulimit -S -f 1; exec "$0" "$@"'] });
  try {
    const c = await connect(server.wsUrl);
    const stopped = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.recording?.state === 'stopped'), 'recording stopped in the scene', 15000);
    assert.ok(validateScene(stopped), JSON.stringify(validateScene.errors));
    assert.match(stopped.recording.problem, /cannot write frames\/\d+\.jpg: File too large/);
    await new Promise((r) => setTimeout(r, 2000));
    assert.equal((server.stderr().match(/recording stopped/g) ?? []).length, 1, server.stderr());
    // Nothing half-written: no JPEG without its line, no empty file, no temporary.
    const files = () => fs.readdirSync(path.join(dir, 'frames'));
    assert.deepEqual(files(), []);
    assert.deepEqual(fs.readdirSync(dir).filter((n) => n.includes('.tmp')), []);
    // Space again: within the 5 s retry it writes, says so once, and the scene follows.
    execFileSync('prlimit', ['--pid', String(server.proc.pid), '--fsize=unlimited:unlimited']);
    c.texts.length = 0;
    const writing = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.recording?.state === 'writing' && m.recording.frames_written > 3), 'recording resumed in the scene', 15000);
    assert.ok(writing.recording.frames_lost > 0);
    assert.equal(writing.recording.problem, undefined);
    assert.match(server.stderr(), /recording resumed \(\d+ frames were not kept\)/);
    c.close();
  } finally {
    await server.stop();
  }
  // What it kept replays: every line's JPEG whole, no malformed line.
  const rows = readFrames(dir);
  assert.ok(rows.length > 3, `${rows.length} frames kept`);
  for (const r of rows) assert.ok(fs.statSync(path.join(dir, r.file)).size > 1024, r.file);
  assert.deepEqual(fs.readdirSync(dir).filter((n) => n.includes('.tmp')), []);
  const replay = await startServer(['--port', '0', '--replay', dir]);
  await replay.stop();
});
