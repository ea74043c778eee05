// The README's tables of the page's keys and URL parameters stay true (issue 23): every key the
// page binds (web/keys.js) is in the keys table, no key does two things, and every URL parameter
// the page reads (web/app.js) is in the parameters table.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..');
const README = fs.readFileSync(path.join(ROOT, 'README.md'), 'utf8');
const APP = fs.readFileSync(path.join(ROOT, 'web', 'app.js'), 'utf8');

// The rows of the README table whose header's first cell is `first`.
function tableRows(first) {
  const lines = README.split('\n');
  const start = lines.findIndex((l) => l.startsWith(`| ${first} |`));
  assert.ok(start >= 0, `README has a table headed "${first}"`);
  const rows = [];
  for (let i = start + 2; i < lines.length && lines[i].startsWith('|'); ++i) rows.push(lines[i].split('|')[1]);
  return rows;
}
const codes = (cells) => new Set(cells.flatMap((c) => [...c.matchAll(/`([^`]+)`/g)].map((m) => m[1].replace(/=.*$/, ''))));

test('every key the page binds is in the README, and no key does two things', async () => {
  const { KEYS } = await import('../../web/keys.js');
  const documented = codes(tableRows('key'));
  const seen = new Map();
  for (const k of KEYS) {
    for (const key of k.keys) {
      assert.ok(!seen.has(key), `key ${key} is bound to both ${seen.get(key)} and ${k.action}`);
      seen.set(key, k.action);
    }
    const shown = (k.show ?? k.keys[0]).split(' / ')[0];
    const name = shown === '−' ? '−' : shown;
    assert.ok(documented.has(name) || documented.has(k.keys[0]) || documented.has(k.keys[0].toUpperCase()),
      `${k.action} (${shown}) is not in the README's keys table`);
  }
});

test('every URL parameter the page reads is in the README', () => {
  const read = new Set([...APP.matchAll(/(?:params\.(?:get|has)|numberParam)\('([A-Za-z_]+)'/g)].map((m) => m[1]));
  assert.ok(read.size > 10, `found ${[...read]}`);
  const documented = codes(tableRows('URL parameter'));
  for (const name of read) assert.ok(documented.has(name), `?${name} is read by web/app.js but not in the README's table`);
});
