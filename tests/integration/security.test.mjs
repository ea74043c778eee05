// Remote sessions (issue 22): connection slots, the hello timeout, Origin checks, token lockout,
// token length, log hygiene and HTTP answers. A real server, real WebSocket clients on loopback; each attack
// as the issue found it (128 silent sockets locked the pilot out; any web page could connect).
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import { execFileSync } from 'node:child_process';
import fs from 'node:fs';
import https from 'node:https';
import net from 'node:net';
import path from 'node:path';
import { startServer, runServer, DEMO_ARGS, SOURCE_DIR } from '../lib/server.mjs';
import { Client } from '../lib/client.mjs';
import { hello, view, FRAME_HEADER_BYTES } from '../../proto/js/protocol.js';

const PILOT_TOKEN = 'security-test-pilot';
const OUT = process.env.EGOEXO_TEST_OUTPUT ?? '/tmp';
let server;
before(async () => {
  process.env.EGOEXO_PILOT_TOKEN = PILOT_TOKEN;
  server = await startServer([...DEMO_ARGS, '--port', '0', '--max-clients', '6', '--hello-timeout', '2',
    '--allow-origin', 'http://cockpit.example:8080', '--observer-cameras', '2']);
});
after(async () => { await server?.stop(); });

async function open(options = {}) {
  const c = new Client(server.wsUrl, options);
  await c.open();
  return c;
}
async function sayHello(c, role, token) {
  c.send(hello(role, `${role}-${Math.random()}`, token));
  return c.waitFor(() => c.texts.find((m) => m.type === 'welcome' || m.type === 'error') || c.closed, 'a welcome, an error or a close', 5000);
}
const closedWith = (c, what) => c.waitFor(() => c.closed, what, 8000);

test('silent sockets cannot lock the pilot out; they are closed after the hello timeout', async () => {
  const silent = [];
  for (let i = 0; i < 6; ++i) silent.push(await open());  // every slot, none says hello
  const pilot = await open();
  const welcome = await sayHello(pilot, 'pilot', PILOT_TOKEN);
  assert.equal(welcome.type, 'welcome', JSON.stringify(welcome));
  const evicted = await closedWith(silent[0], 'the oldest silent socket closed');
  assert.match(evicted.reason, /closed to make room/);
  // The others go once their 2 s are up; the pilot stays.
  const late = await closedWith(silent[5], 'the hello timeout');
  assert.match(late.reason, /no hello within 2 s/);
  assert.equal(pilot.closed, null);
  pilot.close();
});

test('observers cannot take the slots kept for pilot and trainer', async () => {
  const observers = [];
  for (let i = 0; i < 4; ++i) {
    const c = await open();
    assert.equal((await sayHello(c, 'observer')).type, 'welcome');
    observers.push(c);
  }
  const fifth = await open();
  fifth.send(hello('observer', 'fifth'));
  const refused = await closedWith(fifth, 'the fifth observer refused');
  assert.match(refused.reason, /observer slots are full \(4; the other 2 are kept for pilot and trainer\)/);
  const pilot = await open();
  assert.equal((await sayHello(pilot, 'pilot', PILOT_TOKEN)).type, 'welcome');
  for (const c of [...observers, pilot]) c.close();
  await new Promise((r) => setTimeout(r, 300));
});

test('a page from another origin is refused; the own origin and --allow-origin are not', async () => {
  const host = new URL(server.url).host;
  const evil = await open({ origin: 'http://evil.example' });
  const refused = await closedWith(evil, 'the forged origin refused');
  assert.equal(refused.code, 1008);
  assert.match(refused.reason, /origin http:\/\/evil\.example is not allowed/);
  for (const origin of [`http://${host}`, 'http://cockpit.example:8080']) {
    const c = await open({ origin });
    assert.equal((await sayHello(c, 'observer')).type, 'welcome', origin);
    c.close();
  }
  const metrics = await (await fetch(server.url + 'metrics')).text();
  assert.match(metrics, /egoexo_clients_refused_total [1-9]/);
});

test('a token set in the environment must be long enough', async () => {
  const saved = process.env.EGOEXO_PILOT_TOKEN;
  process.env.EGOEXO_PILOT_TOKEN = 'short';
  try {
    const r = await runServer([...DEMO_ARGS, '--port', '0']);
    assert.equal(r.code, 2);
    assert.match(r.stderr, /EGOEXO_PILOT_TOKEN is 5 characters long; a token needs at least 16/);
  } finally {
    process.env.EGOEXO_PILOT_TOKEN = saved;
  }
});

test('HTTP: 404 for unknown paths, 405 for other methods, HEAD without a body', async () => {
  // These all used to answer 200 with the health JSON.
  for (const p of ['nonexistent', 'healthzzz', 'proto/nonexistent.js']) {
    const r = await fetch(server.url + p);
    assert.equal(r.status, 404, p);
    assert.match(await r.text(), /^not found: \//);
  }
  for (const method of ['POST', 'PUT', 'DELETE', 'PATCH']) {
    const r = await fetch(server.url + 'healthz', { method });
    assert.equal(r.status, 405, method);
    assert.equal(r.headers.get('allow'), 'GET, HEAD');
  }
  assert.equal((await fetch(server.url + 'healthz')).status, 200);
  // Health that means something: the render thread's progress and the scene's age (a stuck
  // render answers 503 "stalled"; that cannot be provoked from outside, so only the healthy
  // side is tested here).
  const health = await (await fetch(server.url + 'healthz')).json();
  assert.equal(health.status, 'ok');
  assert.ok(health.render_s_since_progress >= 0 && health.render_s_since_progress < 2, JSON.stringify(health));
  assert.ok(health.scene_s_since_change >= 0 && health.scene_s_since_change < 5, JSON.stringify(health));
  assert.equal(health.input_state, 'ground_truth');  // the demo on its true poses
  // HEAD: the length of what GET would send, and nothing after the headers (a raw socket: an HTTP
  // client would hide a body that should not be there).
  const { port } = new URL(server.url);
  for (const p of ['/metrics', '/healthz', '/index.html']) {
    const raw = await new Promise((resolve, reject) => {
      const socket = net.connect(Number(port), '127.0.0.1', () =>
        socket.write(`HEAD ${p} HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n`));
      let data = '';
      socket.on('data', (d) => { data += d; });
      socket.on('end', () => resolve(data));
      socket.on('error', reject);
      setTimeout(() => { socket.destroy(); resolve(data); }, 3000);
    });
    const [head, body] = raw.split('\r\n\r\n');
    assert.match(head, /^HTTP\/1\.1 200/, p);
    assert.match(head, /content-length: [1-9]/i, p);
    assert.equal(body, '', `${p}: ${body.length} bytes after the headers`);
  }
});

test('a web root holding a symlink out of it is refused at start', async () => {
  const root = path.join(OUT, 'security-web-root');
  fs.rmSync(root, { recursive: true, force: true });
  fs.cpSync(path.join(SOURCE_DIR, 'web'), root, { recursive: true });
  fs.symlinkSync('/etc/passwd', path.join(root, 'passwd.txt'));
  const r = await runServer([...DEMO_ARGS, '--port', '0', '--web-root', root]);
  assert.equal(r.code, 2);
  assert.match(r.stderr, /passwd\.txt, a symlink that leads out of it/);
});

test('observers are capped: views scaled to 1280x720 at 15 frames/s, and welcome says so', async () => {
  const c = await open();
  const welcome = await sayHello(c, 'observer');
  assert.deepEqual(welcome.limits, { max_width: 1280, max_height: 720, max_fps: 15, max_cameras: 2, max_mbit_s: 24, max_message_bytes: 65536 });
  c.send(view({ seq: 7, width: 1920, height: 1080, max_fps: 60 }));
  const f = await c.waitFrame(7, 10000);
  assert.equal(f.header.width, 1280);
  assert.equal(f.header.height, 720);
  // The pilot keeps the full limits.
  const p = await open();
  const pw = await sayHello(p, 'pilot', PILOT_TOKEN);
  assert.equal(pw.limits.max_width, 1920);
  p.send(view({ seq: 3, width: 1920, height: 1080 }));
  assert.equal((await p.waitFrame(3, 10000)).header.width, 1920);
  c.close();
  p.close();
  await new Promise((r) => setTimeout(r, 300));
});

test('observers hold at most --observer-cameras distinct cameras: another gets busy, a shared one is free', async () => {
  const o = [];
  for (let i = 0; i < 3; ++i) {
    const c = await open();
    assert.equal((await sayHello(c, 'observer')).type, 'welcome');
    o.push(c);
  }
  const orbit = (seq, yaw) => view({ seq, yaw, width: 320, height: 240 });
  o[0].send(orbit(1, 10));
  o[1].send(orbit(1, 20));
  await o[0].waitFrame(1, 10000);
  await o[1].waitFrame(1, 10000);
  o[2].send(orbit(1, 30));  // a third camera
  const busy = await o[2].waitText('error');
  assert.equal(busy.code, 'busy');
  assert.match(busy.message, /observers hold all 2 cameras.*follow the pilot/);
  o[2].send(orbit(2, 20));  // the second one's camera: one render serves both
  await o[2].waitFrame(2, 10000);
  assert.equal(o[2].frames.some((f) => f.header.seq === 1), false, 'the refused view was never rendered');
  // The camera's own frames take no camera.
  o[2].send(view({ seq: 3, mode: 'ego' }));
  await o[2].waitFrame(3, 10000);
  // A camera frees when its observer leaves.
  o[0].close();
  await new Promise((r) => setTimeout(r, 300));
  o[2].send(orbit(4, 30));
  await o[2].waitFrame(4, 10000);
  for (const c of o.slice(1)) c.close();
  await new Promise((r) => setTimeout(r, 300));
});

test('observers share --observer-mbit-s evenly: 5 of them together stay under it, the pilot does not count', async () => {
  // 1 Mbit/s for the class: 125,000 bytes/s shared by 5 observers, 25,000 each. One 640x480
  // orbit frame is 20-60 kB, so each observer may get a frame every 1-2 s instead of 15 a second.
  const capped = await startServer([...DEMO_ARGS, '--port', '0', '--observer-mbit-s', '1']);
  const connect = async (role, token) => {
    const c = new Client(capped.wsUrl);
    await c.open();
    c.send(hello(role, `${role}-bandwidth`, token));
    const welcome = await c.waitText('welcome', { timeoutMs: 10000 });
    return { c, welcome };
  };
  try {
    const observers = [];
    for (let i = 0; i < 5; ++i) observers.push(await connect('observer'));
    assert.equal(observers[0].welcome.limits.max_mbit_s, 1);
    const pilot = await connect('pilot', PILOT_TOKEN);
    assert.equal(pilot.welcome.limits.max_mbit_s, 0, 'no limit for the pilot');
    // The same camera for the observers (one render), another for the pilot; the scene moves, so
    // every session would get 15 frames/s without the cap.
    const orbit = (seq, yaw) => view({ seq, yaw, width: 640, height: 480, max_fps: 15 });
    for (const { c } of observers) c.send(orbit(1, 30));
    pilot.c.send(orbit(1, 60));
    for (const { c } of [...observers, pilot]) await c.waitFrame(1, 15000);
    const bytes = (c) => c.frames.reduce((sum, f) => sum + FRAME_HEADER_BYTES + f.header.jpegBytes, 0);
    const largest = Math.max(...observers.map(({ c }) => Math.max(...c.frames.map((f) => FRAME_HEADER_BYTES + f.header.jpegBytes))));
    const before = observers.map(({ c }) => bytes(c));
    const pilotBefore = bytes(pilot.c);
    const t0 = performance.now();
    await new Promise((r) => setTimeout(r, 6000));
    const seconds = (performance.now() - t0) / 1000;
    const observerBytes = observers.reduce((sum, { c }, i) => sum + bytes(c) - before[i], 0);
    const pilotBytes = bytes(pilot.c) - pilotBefore;
    const rate = observerBytes / seconds;
    console.log(`observers together: ${(rate * 8 / 1e6).toFixed(3)} Mbit/s over ${seconds.toFixed(1)} s ` +
      `(cap 1); the pilot: ${(pilotBytes / seconds * 8 / 1e6).toFixed(3)} Mbit/s`);
    // A token bucket's bound: the budget over the window plus one frame each already paid for.
    assert.ok(observerBytes <= 125000 * seconds + observers.length * 2 * largest,
      `observers received ${observerBytes} bytes in ${seconds.toFixed(1)} s, over the 1 Mbit/s cap`);
    observers.forEach(({ c }, i) => assert.ok(bytes(c) > before[i], `observer ${i} still gets frames`));
    assert.ok(pilotBytes > 125000 * seconds / observers.length, 'the pilot is not held to an observer\'s share');
    for (const { c } of [...observers, pilot]) c.close();
  } finally {
    await capped.stop();
  }
});

test('TLS: --tls-cert and --tls-key serve HTTPS and WSS; a bad pair is refused at start', async () => {
  // A self-signed certificate made here with openssl (Debian's package), for 127.0.0.1.
  const dir = path.join(OUT, 'security-tls');
  fs.rmSync(dir, { recursive: true, force: true });
  fs.mkdirSync(dir, { recursive: true });
  const cert = path.join(dir, 'cert.pem'), key = path.join(dir, 'key.pem');
  execFileSync('openssl', ['req', '-x509', '-newkey', 'rsa:2048', '-nodes', '-days', '2', '-subj', '/CN=127.0.0.1',
    '-addext', 'subjectAltName=IP:127.0.0.1', '-keyout', key, '-out', cert], { stdio: 'ignore' });
  const tls = await startServer([...DEMO_ARGS, '--port', '0', '--tls-cert', cert, '--tls-key', key]);
  try {
    assert.match(tls.url, /^https:/);
    const ca = fs.readFileSync(cert);
    // HTTPS, verified against the certificate (no "insecure" switch).
    const body = await new Promise((resolve, reject) => {
      https.get(tls.url + 'healthz', { ca }, (res) => {
        let data = '';
        res.on('data', (d) => { data += d; });
        res.on('end', () => resolve({ status: res.statusCode, data }));
      }).on('error', reject);
    });
    assert.equal(body.status, 200);
    assert.match(body.data, /"status":"ok"/);
    // WSS: the pilot's hello and a frame.
    const c = new Client(tls.wsUrl, { ca });
    await c.open();
    c.send(hello('pilot', 'tls pilot', PILOT_TOKEN));
    assert.equal((await c.waitText('welcome')).role, 'pilot');
    c.send(view({ seq: 1, width: 320, height: 240 }));
    assert.ok((await c.waitFrame(1, 10000)).jpeg.length > 0);
    c.close();
    // Plain HTTP on the TLS port gets no page.
    const plain = await fetch(`http://127.0.0.1:${tls.port}/healthz`).then((r) => r.status, () => 'refused');
    assert.notEqual(plain, 200);
  } finally {
    await tls.stop();
  }
  const half = await runServer([...DEMO_ARGS, '--port', '0', '--tls-cert', cert]);
  assert.equal(half.code, 2);
  assert.match(half.stderr, /--tls-cert and --tls-key go together/);
  const swapped = await runServer([...DEMO_ARGS, '--port', '0', '--tls-cert', key, '--tls-key', cert]);
  assert.equal(swapped.code, 2);
  assert.match(swapped.stderr, /cannot serve TLS with --tls-cert/);
});

// Last: it locks this server's loopback address out of pilot hellos for a minute.
test('wrong tokens lock the address out for a while; names are logged sanitised', async () => {
  const c = await open();
  for (let i = 0; i < 5; ++i) {
    const e = await sayHello(c, 'pilot', `wrong-token-${i}-xxxxxxxx`);
    assert.equal(e.code, 'forbidden');
    c.texts.length = 0;
  }
  // Now even the right token is refused from this address, with the time to wait.
  const locked = await sayHello(c, 'pilot', PILOT_TOKEN);
  assert.equal(locked.code, 'forbidden');
  assert.match(locked.message, /too many wrong tokens from 127\.0\.0\.1; try again in \d+ s/);
  // Observers need no token and still get in.
  c.texts.length = 0;
  c.send(hello('observer', 'forged\negoexo-server: session 1: hello from \'x\' as pilot'));
  assert.equal((await c.waitText('welcome')).type, 'welcome');
  await new Promise((r) => setTimeout(r, 200));
  assert.doesNotMatch(server.stderr(), /\negoexo-server: session 1: hello from 'x' as pilot/);
  assert.match(server.stderr(), /hello from 'forged\?egoexo-server/);
  c.close();
});
