// A live H.264 stream (issue 9), as a BlueROV2 sends it: the synthetic dive's frames are encoded
// by Debian's GStreamer (gst-launch-1.0, x264enc) into RTP on UDP to 127.0.0.1, and the server
// ingests them live (--gst, the --bluerov2 pipeline on another port): SLAM tracks them, the
// scene reports the input rate, and when the stream stops the server says so and serves on.
import test from 'node:test';
import assert from 'node:assert/strict';
import path from 'node:path';
import { execFileSync, spawn } from 'node:child_process';
import { startServer, SOURCE_DIR, SIM_BIN as SIM } from '../lib/server.mjs';
import { connect, decodeJpeg } from '../lib/client.mjs';

const OUT = process.env.EGOEXO_TEST_OUTPUT ?? '/tmp';
const dive = path.join(OUT, 'live-dive');
const port = 20000 + (process.pid % 20000);

test.before(() => {
  execFileSync(SIM, ['--path', 'lawnmower', '--frames', '120', '--fps', '15', '--out', dive, '--overwrite'], { stdio: 'ignore' });
});

test('an H.264 RTP stream is ingested live; a stream that stops is reported, the server stays', async () => {
  // The receiving pipeline is the --bluerov2 one, on our port.
  const pipeline = `udpsrc port=${port} caps="application/x-rtp,media=video,clock-rate=90000,encoding-name=H264" ! ` +
    'rtph264depay ! avdec_h264 ! videoconvert ! video/x-raw,format=BGR ! appsink drop=true max-buffers=1 sync=false';
  const server = await startServer(['--port', '0', '--gst', pipeline, '--calib', path.join(dive, 'calib.yaml')]);
  const sender = spawn('gst-launch-1.0', ['-q', 'multifilesrc', `location=${path.join(dive, 'frames', '%06d.png')}`, 'index=0', 'stop-index=119',
    'caps=image/png,framerate=15/1', '!', 'pngdec', '!', 'videoconvert', '!', 'x264enc', 'tune=zerolatency', 'speed-preset=ultrafast', 'key-int-max=15',
    '!', 'rtph264pay', 'config-interval=1', 'pt=96', '!', 'udpsink', 'host=127.0.0.1', `port=${port}`], { stdio: 'ignore' });
  try {
    const c = await connect(server.wsUrl);
    const tracking = await c.waitFor(
      () => c.texts.find((m) => m.type === 'scene' && m.tracking_state === 'tracking' && m.slam?.map_points > 50),
      'SLAM tracking the stream', 30000);
    assert.ok(tracking.slam.keyframes >= 2);
    c.send(JSON.stringify({ type: 'view', seq: 1, mode: 'ego' }));
    const ego = decodeJpeg((await c.waitFrame(1, 10000)).jpeg);
    assert.deepEqual([ego.width, ego.height], [640, 480]);
    const rated = await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.stats?.input_frames_per_s > 5), 'the input rate', 10000);
    assert.ok(rated.stats.input_dropped_per_s >= 0);
    // The sender ends after 8 s of video: the scene says there is no signal, the server serves on.
    await c.waitFor(() => c.texts.find((m) => m.type === 'scene' && m.tracking_state === 'no_signal'), 'no_signal', 30000);
    const health = await (await fetch(`${server.url}healthz`)).json();
    assert.equal(health.status, 'ok');
    assert.match(server.stderr(), /no frames from the stream/);
    c.close();
  } finally {
    sender.kill('SIGKILL');
    await server.stop();
  }
});
