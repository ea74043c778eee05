// The tests run on Debian 12's Node 18, whatever Node runs them (issue 27).
//
// 1. Every .js file of the project declares its module type.
// Node reads a `.js` file as an ES module only when the nearest package.json says
// `"type": "module"`. Node 20.19 and 22.7 and later also guess the type from the syntax, so a
// missing declaration passes on a newer Node and fails on Debian 12's Node 18 ("Named export ...
// not found ... is a CommonJS module"). This test does not depend on the Node that runs it: it
// reads each file's nearest package.json itself.
// 2. Every npm package the tests install supports that Node: playwright-core 1.62 and later
// need Node 20 and refuse to start on 18 ("Playwright requires Node.js 20 or higher").
import { test } from 'node:test';
import assert from 'node:assert/strict';
import fs from 'node:fs';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const ROOT = path.resolve(path.dirname(fileURLToPath(import.meta.url)), '..', '..');
// Not the project's own sources: installed packages, build outputs, git's and local tool folders.
const SKIP = new Set(['node_modules', 'build', '.git', '.gl', '.whl', 'out', 'test-output']);

function jsFiles(dir, found = []) {
  for (const entry of fs.readdirSync(dir, { withFileTypes: true })) {
    if (SKIP.has(entry.name)) continue;
    const full = path.join(dir, entry.name);
    if (entry.isDirectory()) jsFiles(full, found);
    else if (entry.isFile() && entry.name.endsWith('.js')) found.push(full);
  }
  return found;
}

// The package.json that decides how Node reads `file`: the nearest one above it.
function scopeOf(file) {
  for (let dir = path.dirname(file); ; dir = path.dirname(dir)) {
    const candidate = path.join(dir, 'package.json');
    if (fs.existsSync(candidate)) return candidate;
    if (dir === path.dirname(dir)) return null;
  }
}

// ES module syntax at the start of a line: an import or export statement.
const ESM_SYNTAX = /^\s*(import\s*[\w{*'"]|export\s+(default|const|let|var|function|class|async|\{|\*))/m;

test('the project has .js files to check', () => {
  assert.ok(jsFiles(ROOT).length >= 5, `expected the page's and proto's .js files under ${ROOT}`);
});

test('every .js file that uses ES module syntax is in a "type": "module" scope', () => {
  const problems = [];
  for (const file of jsFiles(ROOT)) {
    const rel = path.relative(ROOT, file);
    const scope = scopeOf(file);
    const isEsm = ESM_SYNTAX.test(fs.readFileSync(file, 'utf8'));
    if (!scope || path.relative(ROOT, scope).startsWith('..')) {
      if (isEsm) problems.push(`${rel}: ES module syntax, but no package.json in the project declares its type`);
      continue;
    }
    let type;
    try {
      type = JSON.parse(fs.readFileSync(scope, 'utf8')).type;
    } catch (e) {
      problems.push(`${rel}: its scope ${path.relative(ROOT, scope)} is not valid JSON (${e.message})`);
      continue;
    }
    if (isEsm && type !== 'module') {
      problems.push(`${rel}: ES module syntax, but ${path.relative(ROOT, scope)} says "type": ${JSON.stringify(type)} (Node 18 reads it as CommonJS)`);
    }
    if (!isEsm && type === undefined) {
      problems.push(`${rel}: ${path.relative(ROOT, scope)} does not declare "type"`);
    }
  }
  assert.deepEqual(problems, [], problems.join('\n'));
});

// The oldest Node the tests support, from tests/package.json's "engines".
const TESTS = path.join(ROOT, 'tests');
const oldestNode = () => {
  const range = JSON.parse(fs.readFileSync(path.join(TESTS, 'package.json'), 'utf8')).engines.node;
  const m = /^>=\s*(\d+)(?:\.\d+){0,2}$/.exec(range);
  assert.ok(m, `tests/package.json engines.node is "${range}": expected ">=N"`);
  return Number(m[1]);
};

// Whether a package's engines.node range admits major version `major` (the ranges npm packages
// use: ">=N[.x.y]", "^N", "N.x", "*", alternatives joined by "||").
function admits(range, major) {
  return range.split('||').some((alt) => {
    const parts = alt.trim().split(/\s+/).filter(Boolean);
    if (parts.length === 0) return true;
    return parts.every((part) => {
      let m;
      if (part === '*' || part === 'x') return true;
      if ((m = /^>=\s*v?(\d+)/.exec(part))) return major >= Number(m[1]);
      if ((m = /^>\s*v?(\d+)/.exec(part))) return major >= Number(m[1]);  // ">18.0" admits 18.x
      if ((m = /^<=\s*v?(\d+)/.exec(part))) return major <= Number(m[1]);
      if ((m = /^<\s*v?(\d+)(?:\.(\d+))?/.exec(part))) {
        return major < Number(m[1]) || (major === Number(m[1]) && Number(m[2] ?? 0) > 0);
      }
      if ((m = /^[\^~]?v?(\d+)/.exec(part))) return major === Number(m[1]);
      throw new Error(`cannot read the Node range "${range}"`);
    });
  });
}

test('the range reader reads ranges as npm does', () => {
  assert.ok(admits('>=18', 18) && admits('>=10.0.0', 18) && admits('^18.17.0 || >=20', 18));
  assert.ok(!admits('>=20', 18) && !admits('^20.9.0', 18) && !admits('>=18 <18', 18));
  assert.ok(admits('*', 18) && admits('18.x', 18) && !admits('<18', 18));
});

test('every locked npm package supports the oldest tested Node', () => {
  const major = oldestNode();
  assert.ok(major <= 18, `Debian 12 ships Node 18, but tests/package.json says >=${major}`);
  const lock = JSON.parse(fs.readFileSync(path.join(TESTS, 'package-lock.json'), 'utf8'));
  const refused = Object.entries(lock.packages)
    .filter(([name, pkg]) => name && pkg.engines?.node && !admits(pkg.engines.node, major))
    .map(([name, pkg]) => `${name} ${pkg.version} needs Node ${pkg.engines.node}`);
  assert.deepEqual(refused, [], `on Node ${major}: ${refused.join('; ')}`);
});
