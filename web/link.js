// The page's WebSocket link to the server, shared by the main view and the picture-in-picture
// inset: it connects to ws[s]://<this host>/ws, sends the hello as soon as the socket opens, and
// after a lost connection tries again with a backoff of 0.5 s doubling to 8 s (reset by a
// successful open). Messages of a socket the link has replaced or closed are ignored.
export const BACKOFF_FIRST_MS = 500;
export const BACKOFF_MAX_MS = 8000;

export class Link {
  // hello(): the hello message to send on each open; onText(text) and onFrame(arrayBuffer): what
  // the server sent; onChange(state, closeReason): 'connecting', 'open' or 'lost' (retryAt says
  // when next; closeReason is the server's reason for closing, '' when the socket just broke).
  constructor({ hello, onText, onFrame, onChange = () => {} }) {
    this.hello = hello;
    this.onText = onText;
    this.onFrame = onFrame;
    this.onChange = onChange;
    this.ws = null;           // the current socket; null while stopped
    this.retryAt = null;      // performance.now() of the next attempt, or null
    this.delayMs = BACKOFF_FIRST_MS;
    this.timer = null;
    this.running = false;
  }

  get isOpen() { return this.ws?.readyState === WebSocket.OPEN; }

  start() {
    if (this.running) return;
    this.running = true;
    this.delayMs = BACKOFF_FIRST_MS;
    this.#connect();
  }

  // Closes the socket and tries no more (until start()).
  stop(code = 1000, reason = '') {
    this.running = false;
    clearTimeout(this.timer);
    this.timer = null;
    this.retryAt = null;
    const ws = this.ws;
    this.ws = null;
    ws?.close(code, reason);
  }

  // Sends `text` if the socket is open; false otherwise.
  send(text) {
    if (!this.isOpen) return false;
    this.ws.send(text);
    return true;
  }

  #connect() {
    const ws = new WebSocket(`${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`);
    ws.binaryType = 'arraybuffer';
    this.ws = ws;
    this.onChange('connecting');
    ws.onopen = () => {
      if (this.ws !== ws) return;
      this.delayMs = BACKOFF_FIRST_MS;
      this.retryAt = null;
      ws.send(this.hello());
      this.onChange('open');
    };
    ws.onmessage = (e) => {
      if (this.ws !== ws) return;
      if (typeof e.data === 'string') this.onText(e.data);
      else this.onFrame(e.data);
    };
    ws.onclose = (e) => {
      if (this.ws !== ws) return;  // closed on purpose (stop) or replaced
      const delay = this.delayMs;
      this.retryAt = performance.now() + delay;
      this.delayMs = Math.min(BACKOFF_MAX_MS, delay * 2);
      this.onChange('lost', typeof e.reason === 'string' ? e.reason : '');
      this.timer = setTimeout(() => { if (this.running && this.ws === ws) this.#connect(); }, delay);
    };
  }
}
