// A WebSocket test client (the `ws` package: an independent RFC 6455 implementation) with
// helpers to await particular messages.
import WebSocket from 'ws';
import jpeg from 'jpeg-js';
import { parseFrame } from '../../proto/js/protocol.js';

export class Client {
  // `options` go to the `ws` package's WebSocket (`origin`, `headers`, ...).
  constructor(url, options = {}) {
    this.ws = new WebSocket(url, options);
    this.ws.binaryType = 'nodebuffer';
    this.texts = [];    // parsed JSON messages, in order
    this.frames = [];   // {header, jpeg, receivedAt (performance.now(), ms)}
    this.waiters = [];
    this.closed = null; // {code, reason} once closed
    this.ws.on('message', (data, isBinary) => {
      if (isBinary) this.frames.push({ ...parseFrame(data), receivedAt: performance.now() });
      else this.texts.push(JSON.parse(data.toString()));
      this.#poke();
    });
    this.ws.on('close', (code, reason) => {
      this.closed = { code, reason: reason.toString() };
      this.#poke();
    });
    this.ws.on('error', () => {});
  }

  open() {
    return new Promise((resolve, reject) => {
      if (this.ws.readyState === WebSocket.OPEN) return resolve();
      this.ws.once('open', resolve);
      this.ws.once('error', reject);
    });
  }

  send(data) { this.ws.send(data); }

  close() {
    this.ws.close();
  }

  #poke() {
    for (const w of [...this.waiters]) w();
  }

  // Waits until predicate() returns a truthy value; resolves to it.
  waitFor(predicate, what, timeoutMs = 10000) {
    return new Promise((resolve, reject) => {
      const check = () => {
        const v = predicate();
        if (v) {
          this.waiters = this.waiters.filter((w) => w !== check);
          clearTimeout(timer);
          resolve(v);
        }
      };
      const timer = setTimeout(() => {
        this.waiters = this.waiters.filter((w) => w !== check);
        reject(new Error(`timed out after ${timeoutMs} ms waiting for ${what}`));
      }, timeoutMs);
      this.waiters.push(check);
      check();
    });
  }

  // The next text message of `type` after the first `skip` of them.
  waitText(type, { after = 0, timeoutMs } = {}) {
    return this.waitFor(() => this.texts.slice(after).find((m) => m.type === type), `a '${type}' message`, timeoutMs);
  }

  waitFrame(seq, timeoutMs) {
    return this.waitFor(() => this.frames.find((f) => f.header.seq === seq), `a frame for seq ${seq}`, timeoutMs);
  }
}

export function decodeJpeg(bytes) {
  return jpeg.decode(Buffer.from(bytes), { useTArray: true, formatAsRGBA: false });
}

// Mean absolute difference per channel over a window (default: the whole image), 0-255.
export function meanAbsDiff(a, b, { x0 = 0, y0 = 0, w = a.width, h = a.height } = {}) {
  let sum = 0;
  for (let y = y0; y < y0 + h; ++y) {
    for (let x = x0; x < x0 + w; ++x) {
      const i = (y * a.width + x) * 3;
      for (let k = 0; k < 3; ++k) sum += Math.abs(a.data[i + k] - b.data[i + k]);
    }
  }
  return sum / (w * h * 3);
}

// A session that said hello as `role` (a pilot or trainer gives the server's token).
export async function connect(url, role = 'observer', token = undefined) {
  const c = new Client(url);
  await c.open();
  c.send(JSON.stringify({ type: 'hello', role, name: 'test', ...(token ? { token } : {}) }));
  await c.waitText('welcome');
  return c;
}
