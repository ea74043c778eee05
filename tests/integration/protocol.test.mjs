// The protocol as data: the JSON Schemas in proto/schema against the example messages in
// proto/examples (the C++ parser is tested on the same files), the page's protocol module, and
// what a real server sends.
import { test, before, after } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import Ajv from 'ajv';
import { SOURCE_DIR, startServer } from '../lib/server.mjs';
import { Client, connect } from '../lib/client.mjs';
import { hello, view, ping, playback, telemetry } from '../../proto/js/protocol.js';

const schemaDir = path.join(SOURCE_DIR, 'proto', 'schema');
const exampleDir = path.join(SOURCE_DIR, 'proto', 'examples');
const ajv = new Ajv({ allErrors: true, strict: false });
const validators = {};
for (const file of fs.readdirSync(schemaDir)) {
  const schema = JSON.parse(fs.readFileSync(path.join(schemaDir, file), 'utf8'));
  validators[schema.$id] = ajv.compile(schema);
}
const validate = (message) => {
  const v = validators[message.type];
  assert.ok(v, `no schema for message type '${message.type}'`);
  const ok = v(message);
  return { ok, errors: ajv.errorsText(v.errors) };
};

let server;
before(async () => { server = await startServer(); });
after(async () => { await server?.stop(); });

test('every message type has a schema, and the valid examples pass it', () => {
  for (const type of ['hello', 'view', 'ping', 'playback', 'telemetry', 'welcome', 'scene', 'pong', 'error', 'clients']) {
    assert.ok(validators[type], `schema for ${type}`);
  }
  const files = fs.readdirSync(path.join(exampleDir, 'valid'));
  assert.ok(files.length >= 10);
  for (const file of files) {
    const r = validate(JSON.parse(fs.readFileSync(path.join(exampleDir, 'valid', file), 'utf8')));
    assert.ok(r.ok, `${file}: ${r.errors}`);
  }
});

test('the invalid examples fail their schema', () => {
  for (const file of fs.readdirSync(path.join(exampleDir, 'invalid'))) {
    const message = JSON.parse(fs.readFileSync(path.join(exampleDir, 'invalid', file), 'utf8'));
    assert.equal(validate(message).ok, false, `${file} passed its schema`);
  }
});

test('the page\'s message builders produce schema-valid messages', () => {
  for (const text of [hello('observer', 'me'), hello('pilot', 'p', 'tok'), view({ seq: 1, yaw: 10 }),
    view({ mode: 'eob', f: 20 }), view({ mode: 'follow', session: 'pilot' }), ping(3.5),
    playback('speed', { speed: 2 }), telemetry({ depth_m: 3.2, roll_deg: 1, pitch_deg: 2, yaw_deg: 90, altitude_m: null })]) {
    const r = validate(JSON.parse(text));
    assert.ok(r.ok, `${text}: ${r.errors}`);
  }
});

test('what the server sends matches the schemas: welcome, scene, pong, error', async () => {
  const c = await connect(server.wsUrl);
  await c.waitFor(() => c.texts.some((m) => m.type === 'scene' && m.trajectory), 'a scene with a trajectory', 20000);
  c.send(ping(7));
  await c.waitText('pong');
  c.send('{"type":"view","mode":"orbit","width":"wide"}');
  await c.waitText('error');
  for (const m of c.texts) {
    const r = validate(m);
    assert.ok(r.ok, `${JSON.stringify(m).slice(0, 200)}: ${r.errors}`);
  }
  assert.ok(c.texts.some((m) => m.type === 'welcome'));
  c.close();
});
