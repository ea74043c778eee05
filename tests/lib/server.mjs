// Starts the real egoexo-server process for a test and stops it afterwards.
import { spawn } from 'node:child_process';
import path from 'node:path';
import { fileURLToPath } from 'node:url';

const here = path.dirname(fileURLToPath(import.meta.url));
export const SOURCE_DIR = path.resolve(here, '..', '..');
export const SERVER_BIN = process.env.EGOEXO_SERVER ?? path.join(SOURCE_DIR, 'build', 'bin', 'egoexo-server');
export const SIM_BIN = process.env.EGOEXO_SIM ?? path.join(SOURCE_DIR, 'build', 'bin', 'egoexo-sim');
export const EXPORT_BIN = process.env.EGOEXO_EXPORT ?? path.join(SOURCE_DIR, 'build', 'bin', 'egoexo-export');

// Resolves to {port, url, proc, stderr(), stop()} once the server prints its URL.
// The default is the demo on its true poses: the tests of the page, the network and the
// benchmarks measure those, not our SLAM, and on two cores a SLAM-posed demo would share them
// with the browser. The SLAM-posed demo (the server's default) is started explicitly where it
// is what is tested (integration/slam, integration/ground, e2e/page's metric-world test).
export const DEMO_ARGS = ['--demo', '--poses', 'truth'];

// `wrapper` ([command, ...args]) runs the server through another program (bash -c '...; exec
// "$0" "$@"', say), which is given the server's path and arguments.
export function startServer(args = [...DEMO_ARGS, '--port', '0'], { timeoutMs = 30000, wrapper = null } = {}) {
  return new Promise((resolve, reject) => {
    const proc = wrapper
      ? spawn(wrapper[0], [...wrapper.slice(1), SERVER_BIN, ...args], { stdio: ['ignore', 'pipe', 'pipe'] })
      : spawn(SERVER_BIN, args, { stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '';
    let err = '';
    const timer = setTimeout(() => {
      proc.kill('SIGKILL');
      reject(new Error(`server did not print its URL within ${timeoutMs} ms\n${err}`));
    }, timeoutMs);
    proc.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/(https?):\/\/([\d.]+):(\d+)\//);
      if (m) {
        clearTimeout(timer);
        const port = Number(m[3]);
        const tls = m[1] === 'https';
        resolve({
          port,
          url: `${m[1]}://127.0.0.1:${port}/`,
          wsUrl: `${tls ? 'wss' : 'ws'}://127.0.0.1:${port}/ws`,
          proc,
          stderr: () => err,
          stop: () => stopProcess(proc),
        });
      }
    });
    proc.stderr.on('data', (d) => { err += d; });
    proc.on('exit', (code) => {
      clearTimeout(timer);
      reject(new Error(`server exited with ${code} before listening\n${err}`));
    });
  });
}

// Runs the server to completion (for start-up errors): {code, stdout, stderr}.
export function runServer(args, { timeoutMs = 30000 } = {}) {
  return new Promise((resolve) => {
    const proc = spawn(SERVER_BIN, args, { stdio: ['ignore', 'pipe', 'pipe'] });
    let out = '';
    let err = '';
    const timer = setTimeout(() => proc.kill('SIGKILL'), timeoutMs);
    proc.stdout.on('data', (d) => { out += d; });
    proc.stderr.on('data', (d) => { err += d; });
    proc.on('exit', (code) => {
      clearTimeout(timer);
      resolve({ code, stdout: out, stderr: err });
    });
  });
}

export function stopProcess(proc) {
  return new Promise((resolve) => {
    if (proc.exitCode !== null || proc.signalCode !== null) return resolve(proc.exitCode);
    const kill = setTimeout(() => proc.kill('SIGKILL'), 5000);
    proc.once('exit', (code) => { clearTimeout(kill); resolve(code); });
    proc.kill('SIGTERM');
  });
}

// Starts a demo server (with `extraArgs`) on `port` again after one there stopped: the port may
// linger briefly after the old process exits, so it tries a few times.
export async function restartServerOnPort(port, attempts = 6, extraArgs = []) {
  for (let attempt = 0; ; ++attempt) {
    try {
      return await startServer([...DEMO_ARGS, ...extraArgs, '--port', String(port)]);
    } catch (e) {
      if (attempt + 1 >= attempts) throw e;
      await new Promise((r) => setTimeout(r, 1000));
    }
  }
}
