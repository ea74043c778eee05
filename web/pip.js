// Picture-in-picture: a small inset with a second view, on a WebSocket of its own (its own
// hello as an observer named "pip", its own `view` messages and frames; the server renders for
// each connection separately). While the main view is orbit or trailing the inset shows the
// ROV's camera (`ego`); while the main view is the camera it shows the orbit view, with the
// main orbit controls. Closing the inset closes its connection; a lost one reconnects through
// the same Link as the main connection (link.js: 0.5 s doubling to 8 s).
import { parseFrame, hello, view } from './proto/protocol.js';
import { FramePainter } from './frame_painter.js';
import { Link } from './link.js';

export class Pip {
  // box: the inset's element (shown/hidden); canvas: where frames are drawn;
  // getMainMode(): the main view's mode; controls: the OrbitControls; token: for the hello
  // (observers need one only where the server requires it); onError(text): the page's toast.
  constructor({ box, canvas, getMainMode, controls, token, quality = 80, onError = () => {} }) {
    this.box = box;
    this.canvas = canvas;
    this.getMainMode = getMainMode;
    this.controls = controls;
    this.token = token;
    this.quality = quality;
    this.onError = onError;
    this.enabled = false;
    this.session = null;
    this.limits = { max_width: 1920, max_height: 1080 };
    this.link = new Link({
      hello: () => hello('observer', 'pip', this.token),
      onText: (text) => this.#onText(text),
      onFrame: (data) => this.#onFrame(data),
      onChange: (state) => {
        if (state !== 'lost') return;
        this.session = null;
        this.stats.disconnects++;
      },
    });
    this.dirty = false;
    this.sentMode = null;
    this.stats = { framesReceived: 0, framesDrawn: 0, lastSeq: 0, drawnSeq: 0, drawnMode: null,
      welcomes: 0, disconnects: 0, errors: [] };
    this.painter = new FramePainter(canvas, this.stats,
      (text) => this.onError(`picture-in-picture: ${text}`));
    this.seq = 0;
  }

  // The mode the inset shows for the main view's mode.
  get mode() { return this.getMainMode() === 'ego' ? 'orbit' : 'ego'; }

  toggle(on = !this.enabled) {
    if (on === this.enabled) return;
    this.enabled = on;
    this.box.hidden = !on;
    if (on) {
      this.link.start();
    } else {
      this.session = null;
      this.link.stop(1000, 'pip closed');
    }
  }

  // The inset's socket (null while closed).
  get ws() { return this.link.ws; }

  // The main view or its camera changed: the inset may need a new view.
  invalidate() { this.dirty = true; }

  // Called once per animation frame by the page: sends a view when something changed.
  tick() {
    if (!this.enabled || !this.session || !this.link.isOpen) return;
    if (!this.dirty && this.sentMode === this.mode) return;
    this.#sendView();
  }

  #size() {
    const dpr = Math.min(window.devicePixelRatio || 1, 2);
    let w = Math.round(this.canvas.clientWidth * dpr);
    let h = Math.round(this.canvas.clientHeight * dpr);
    const scale = Math.min(1, this.limits.max_width / w, this.limits.max_height / h);
    return [Math.max(16, Math.floor(w * scale)), Math.max(16, Math.floor(h * scale))];
  }

  #sendView() {
    const mode = this.mode;
    this.seq = (this.seq + 1) >>> 0;
    const c = this.controls;
    const [width, height] = this.#size();
    this.link.send(view(mode === 'ego' ? { seq: this.seq, mode: 'ego', max_fps: 15 } : {
      seq: this.seq, mode: 'orbit', yaw: c.yaw, pitch: c.pitch, distance: c.distance,
      target: c.target, fov: c.fov, width, height, quality: this.quality, max_fps: 15,
    }));
    this.sentMode = mode;
    this.stats.lastSeq = this.seq;
    this.dirty = false;
  }

  #onText(text) {
    let msg;
    try { msg = JSON.parse(text); } catch { return this.onError('picture-in-picture: unreadable message'); }
    if (msg.type === 'welcome') {
      this.session = msg.session;
      if (msg.limits) this.limits = msg.limits;
      this.stats.welcomes++;
      this.dirty = true;  // this session's first view
    } else if (msg.type === 'error') {
      this.stats.errors.push(msg);
      this.onError(`picture-in-picture: ${msg.message} (${msg.code})`);
    }
  }

  #onFrame(data) {
    let frame;
    try { frame = parseFrame(data); } catch (e) { return this.onError(`picture-in-picture: bad frame: ${e.message}`); }
    this.stats.framesReceived++;
    this.painter.show(frame);
  }
}
