// The EgoExo page: connects to /ws, asks for the orbit view the controls describe, draws each
// JPEG frame, and shows frame rate and latency. Test hooks live in window.egoexo.
import { parseFrame, hello, view, ping } from './proto/protocol.js';
import { OrbitControls } from './orbit.js';

const canvas = document.getElementById('view');
const ctx = canvas.getContext('2d');
const $ = (id) => document.getElementById(id);

const params = new URLSearchParams(location.search);
const state = {
  mode: ['orbit', 'ego', 'eob'].includes(params.get('mode')) ? params.get('mode') : 'orbit',
  eobF: Number(params.get('f') ?? 40),  // EOB distance: buffered frames back
  ws: null,
  seq: 0,
  sentAt: new Map(),      // seq -> performance.now() when its view was sent
  dirty: true,            // the camera changed since the last view we sent
  limits: { max_width: 1920, max_height: 1080 },
  session: null,
  reconnectMs: 500,
  drawing: false,
  pendingFrame: null,     // newest frame waiting to be drawn (latest wins)
  frameTimes: [],         // arrival times over the last second, for fps
  latencyMs: null,        // view -> first frame answering it, smoothed
  stats: { framesReceived: 0, framesDrawn: 0, lastSeq: 0, lastFrameSeq: 0, errors: [] },
};

const controls = new OrbitControls(canvas, () => { if (state.mode === 'orbit') state.dirty = true; });

// View modes: buttons and keys 1/2 (3, the trailing view, is not built yet: shown disabled).
function setMode(mode) {
  const button = document.querySelector(`#modes button[data-mode="${mode}"]`);
  if (!button || button.disabled) return;
  state.mode = mode;
  $('mode').textContent = { ego: 'camera', eob: `trailing, f = ${state.eobF}`, orbit: 'orbit' }[mode];
  $('eob-control').hidden = mode !== 'eob';
  for (const b of document.querySelectorAll('#modes button')) {
    b.setAttribute('aria-pressed', String(b.dataset.mode === mode));
  }
  state.dirty = true;
}
for (const b of document.querySelectorAll('#modes button')) b.addEventListener('click', () => setMode(b.dataset.mode));
const eobSlider = $('eob-f');
eobSlider.value = String(state.eobF);
$('eob-f-value').textContent = String(state.eobF);
eobSlider.addEventListener('input', () => {
  state.eobF = Number(eobSlider.value);
  $('eob-f-value').textContent = String(state.eobF);
  $('mode').textContent = `trailing, f = ${state.eobF}`;
  state.dirty = true;
});
window.addEventListener('keydown', (e) => {
  const mode = { 1: 'orbit', 2: 'ego', 3: 'eob' }[e.key];
  if (mode) setMode(mode);
});
window.egoexo = { state, controls, stats: state.stats };

function showError(text) {
  const toast = $('toast');
  toast.textContent = text;
  toast.hidden = false;
  clearTimeout(showError.timer);
  showError.timer = setTimeout(() => { toast.hidden = true; }, 5000);
}

function viewSize() {
  const dpr = Math.min(window.devicePixelRatio || 1, 2);
  let w = Math.round(canvas.clientWidth * dpr);
  let h = Math.round(canvas.clientHeight * dpr);
  const scale = Math.min(1, state.limits.max_width / w, state.limits.max_height / h);
  w = Math.max(16, Math.floor(w * scale));
  h = Math.max(16, Math.floor(h * scale));
  return [w, h];
}

function sendView() {
  if (!state.ws || state.ws.readyState !== WebSocket.OPEN || !state.session) return;
  const [width, height] = viewSize();
  state.seq = (state.seq + 1) >>> 0;
  state.sentAt.set(state.seq, performance.now());
  if (state.sentAt.size > 256) state.sentAt.delete(state.sentAt.keys().next().value);
  const quality = Number(params.get('quality') ?? 80);
  state.ws.send(view(state.mode === 'ego' ? { seq: state.seq, mode: 'ego', max_fps: 30 }
    : state.mode === 'eob' ? { seq: state.seq, mode: 'eob', f: state.eobF, quality, max_fps: 30 }
    : {
      seq: state.seq, mode: 'orbit', yaw: controls.yaw, pitch: controls.pitch,
      distance: controls.distance, target: controls.target, fov: controls.fov,
      width, height, quality: Number(params.get('quality') ?? 80), max_fps: 30,
    }));
  state.stats.lastSeq = state.seq;
  state.dirty = false;
}

function onFrame(data) {
  let frame;
  try {
    frame = parseFrame(data);
  } catch (e) {
    showError(`bad frame from the server: ${e.message}`);
    return;
  }
  const now = performance.now();
  const sent = state.sentAt.get(frame.header.seq);
  if (sent !== undefined) {  // the first frame answering this view
    const ms = now - sent;
    state.latencyMs = state.latencyMs === null ? ms : 0.8 * state.latencyMs + 0.2 * ms;
    state.sentAt.delete(frame.header.seq);
  }
  state.frameTimes.push(now);
  while (state.frameTimes[0] < now - 1000) state.frameTimes.shift();
  state.stats.framesReceived++;
  state.stats.lastFrameSeq = frame.header.seq;
  $('hud-render').textContent = frame.header.renderMs.toFixed(1);
  $('hud-size').textContent = `${frame.header.width}×${frame.header.height}, ${(frame.jpeg.byteLength / 1024).toFixed(0)} KB`;
  state.pendingFrame = frame;
  drawNext();
}

// Decodes and draws the newest frame; frames arriving meanwhile replace each other.
async function drawNext() {
  if (state.drawing || !state.pendingFrame) return;
  state.drawing = true;
  const frame = state.pendingFrame;
  state.pendingFrame = null;
  try {
    const bitmap = await createImageBitmap(new Blob([frame.jpeg], { type: 'image/jpeg' }));
    if (canvas.width !== bitmap.width || canvas.height !== bitmap.height) {
      canvas.width = bitmap.width;
      canvas.height = bitmap.height;
    }
    ctx.drawImage(bitmap, 0, 0);
    bitmap.close();
    state.stats.framesDrawn++;
    state.stats.drawnSeq = frame.header.seq;
  } catch (e) {
    showError(`could not decode a frame: ${e.message}`);
  } finally {
    state.drawing = false;
    if (state.pendingFrame) drawNext();
  }
}

function onText(text) {
  let msg;
  try {
    msg = JSON.parse(text);
  } catch {
    return showError('unreadable message from the server');
  }
  switch (msg.type) {
    case 'welcome':
      state.session = msg.session;
      state.limits = msg.limits;
      $('hud-session').textContent = `${msg.session} (${msg.role})`;
      state.dirty = true;
      break;
    case 'scene': {
      const first = controls.rovPosition === null;
      controls.rovPosition = msg.rov_pose.position;
      if (first && !params.has('yaw')) {  // start behind the vehicle
        controls.yaw = (msg.rov_pose.heading_deg + 180 + 360) % 360;
        state.dirty = true;
      }
      $('hud-clients').textContent = msg.clients;
      break;
    }
    case 'pong':
      if (typeof msg.t === 'number') $('hud-rtt').textContent = (performance.now() - msg.t).toFixed(1);
      break;
    case 'error':
      state.stats.errors.push(msg);
      showError(`server: ${msg.message} (${msg.code})`);
      break;
    default:
      break;
  }
}

function connect() {
  const url = `${location.protocol === 'https:' ? 'wss' : 'ws'}://${location.host}/ws`;
  const ws = new WebSocket(url);
  ws.binaryType = 'arraybuffer';
  state.ws = ws;
  $('hud-link').textContent = 'connecting…';
  ws.onopen = () => {
    state.reconnectMs = 500;
    $('hud-link').textContent = 'connected';
    ws.send(hello(params.get('role') ?? 'observer', params.get('name') ?? 'browser'));
  };
  ws.onmessage = (e) => (typeof e.data === 'string' ? onText(e.data) : onFrame(e.data));
  ws.onclose = () => {
    state.session = null;
    $('hud-link').textContent = `lost; retrying in ${(state.reconnectMs / 1000).toFixed(1)} s`;
    setTimeout(connect, state.reconnectMs);
    state.reconnectMs = Math.min(8000, state.reconnectMs * 2);
  };
}

for (const key of ['yaw', 'pitch', 'distance', 'fov']) {
  if (params.has(key)) controls[key] = Number(params.get(key));
}
window.addEventListener('resize', () => { state.dirty = true; });
setInterval(() => {
  if (state.ws?.readyState === WebSocket.OPEN) state.ws.send(ping(performance.now()));
  $('hud-fps').textContent = state.frameTimes.length;
  $('hud-latency').textContent = state.latencyMs === null ? '–' : state.latencyMs.toFixed(1);
}, 1000);
// Views go out at most once per display frame, and only when the camera changed.
(function tick() {
  if (state.dirty) sendView();
  requestAnimationFrame(tick);
})();
setMode(state.mode);
connect();
