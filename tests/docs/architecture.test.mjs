// The project's docs stand alone and name what exists (issue 20): every repository path that
// docs/ARCHITECTURE.md names exists, its data-flow diagram names files, and no doc sends a reader
// to files outside the repository (a clone has no ../shared; only the tests' data lives there).
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..');
const ARCH = path.join(ROOT, 'docs', 'ARCHITECTURE.md');
// The repository's top-level folders (so that a new folder's paths are checked too).
const TOP = fs.readdirSync(ROOT, { withFileTypes: true })
  .filter((e) => e.isDirectory() && !e.name.startsWith('.') && !['build', 'node_modules', 'out', 'test-output'].includes(e.name))
  .map((e) => e.name);
// A path: one of the top-level folders, then path characters; a placeholder (<folder>) is not one.
const PATH = new RegExp(`(?<![\\w./-])((?:${TOP.join('|')})/[\\w./-]*)`, 'g');

export function namedPaths(text) {
  const found = new Set();
  for (const m of text.matchAll(PATH)) {
    const p = m[1].replace(/[.,:;]+$/, '');
    if (!p.includes('<')) found.add(p);
  }
  return [...found];
}

test('the path reader finds the paths a page names', () => {
  assert.deepEqual(namedPaths('see `server/src/ws_server.cc`, docs/GROUND.md. and web/ or x/common/y'),
    ['server/src/ws_server.cc', 'docs/GROUND.md', 'web/']);
});

test('every path docs/ARCHITECTURE.md names exists', () => {
  assert.ok(TOP.includes('pipeline') && TOP.includes('server'), `top-level folders: ${TOP}`);
  const paths = namedPaths(fs.readFileSync(ARCH, 'utf8'));
  assert.ok(paths.length >= 30, `expected the page to name its files, found ${paths.length}`);
  const missing = paths.filter((p) => !fs.existsSync(path.join(ROOT, p)));
  assert.deepEqual(missing, [], `named in docs/ARCHITECTURE.md but not in the repository: ${missing.join(', ')}`);
});

test('the data-flow diagram is drawn from files that exist', () => {
  const text = fs.readFileSync(ARCH, 'utf8');
  const flow = text.split('## Data flow')[1].split('\n## ')[0];
  const diagram = flow.split('```')[1];
  assert.ok(diagram, 'docs/ARCHITECTURE.md has a diagram in its "Data flow" section');
  const boxes = namedPaths(diagram);
  assert.ok(boxes.length >= 15, `the diagram names ${boxes.length} files`);
  for (const stage of ['slam/', 'ground/', 'renderer/', 'server/src/ws_server.cc', 'server/src/render_service.cc']) {
    assert.ok(boxes.some((b) => b.startsWith(stage)), `the diagram shows ${stage}`);
  }
});

function markdownFiles(dir, found = []) {
  for (const entry of fs.readdirSync(dir, { withFileTypes: true })) {
    if (['node_modules', 'build', '.git', 'test-output'].includes(entry.name)) continue;
    const full = path.join(dir, entry.name);
    if (entry.isDirectory()) markdownFiles(full, found);
    else if (entry.name.endsWith('.md')) found.push(full);
  }
  return found;
}

test('no doc points outside the repository, except to the test data', () => {
  const outside = [];
  for (const file of markdownFiles(ROOT)) {
    fs.readFileSync(file, 'utf8').split('\n').forEach((line, i) => {
      for (const m of line.matchAll(/\.\.\/shared\/[\w./-]*/g)) {
        if (!m[0].startsWith('../shared/data')) outside.push(`${path.relative(ROOT, file)}:${i + 1}: ${m[0]}`);
      }
      if (/\bDESIGN\.md\b|\bSTYLE\.md\b/.test(line)) outside.push(`${path.relative(ROOT, file)}:${i + 1}: names a file outside the repository`);
    });
  }
  assert.deepEqual(outside, [], outside.join('\n'));
});
