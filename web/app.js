// The EgoExo page: connects to /ws, asks for the orbit view the controls describe, draws each
// JPEG frame, and shows frame rate, latency, the dive's state, a minimap and an altitude plot.
// Test hooks live in window.egoexo. Angles in degrees, distances in metres, world z up.
import { parseFrame, hello, view, ping, playback, record, telemetry, pushView, FRAME_FLAG_VEHICLE_HIDDEN, FRAME_FLAG_REDUCED } from './proto/protocol.js';
import { Link } from './link.js';
import { OrbitControls } from './orbit.js';
import { bindKeys, renderHelp } from './keys.js';
import { NONE, num, lakeValue, setText, TrackingClock, scaleText, errorText, viewStatus } from './hud.js';
import { Minimap } from './minimap.js';
import { StripPlot } from './plot.js';
import { listenToCockpit } from './cockpit.js';
import { Pip } from './pip.js';
import { FramePainter } from './frame_painter.js';
import { ServerClock, FrameRate, LinkStatus, STALE_AFTER_MS } from './link_status.js';
import { instrumentFields, alarms } from './instruments.js';
import { Timeline } from './timeline.js';
import { drawCues, legendText, toCamera, pixelOf } from './cues.js';

const canvas = document.getElementById('view');
const $ = (id) => document.getElementById(id);

// URL parameters: mode, role, name, f, yaw, pitch, distance, fov, quality, compact, points, clearance,
// depthVar, headingVar. A malformed number is reported and ignored, not turned into NaN.
const params = new URLSearchParams(location.search);
// Tokens leave the address bar and the history after the first load (issue 22: they stayed in
// URLs, where a screenshot, a shared link or the browser's history gives them away). This tab's
// sessionStorage keeps them, so that a reload still says hello with them.
for (const key of ['token', 'observer_token']) {
  try {
    if (params.has(key)) sessionStorage.setItem(`egoexo.${key}`, params.get(key));
    else if (sessionStorage.getItem(`egoexo.${key}`) !== null) params.set(key, sessionStorage.getItem(`egoexo.${key}`));
  } catch { /* storage refused (a sandboxed frame): the token stays in memory only */ }
}
{
  const shown = new URLSearchParams(location.search);
  if (shown.has('token') || shown.has('observer_token')) {
    shown.delete('token');
    shown.delete('observer_token');
    const query = shown.toString();
    history.replaceState(history.state, '', `${location.pathname}${query ? `?${query}` : ''}${location.hash}`);
  }
}
const badParams = [];
function numberParam(key, fallback) {
  if (!params.has(key)) return fallback;
  const v = Number(params.get(key));
  if (params.get(key).trim() === '' || !Number.isFinite(v)) {
    badParams.push(`${key}=${params.get(key)}`);
    return fallback;
  }
  return v;
}
const MODES = ['orbit', 'ego', 'eob', 'follow'];
if (params.has('mode') && !MODES.includes(params.get('mode'))) badParams.push(`mode=${params.get('mode')}`);
const quality = Math.min(100, Math.max(1, Math.round(numberParam('quality', 80))));  // JPEG
// ?clearance=M: this page's own clearance alarm (metres), when it should warn earlier than the
// server's (--clearance-m).
const pageClearanceM = params.has('clearance') ? Math.min(100, Math.max(0, numberParam('clearance', NaN))) : null;
const state = {
  mode: MODES.includes(params.get('mode')) ? params.get('mode') : 'orbit',
  followMissingAt: null,  // follow mode: when the server said there was no pilot to follow
  // The trailing view's distance back (issue 23: f = 0-10 showed a blank frame or the vehicle's
  // body): metres travelled (the view's back_m) by default, or frames (f), seconds (back_s), or
  // auto; eobF is the current unit's value. ?f=N, ?back_m=M, ?back_s=S or ?auto=1 choose one.
  eobUnit: params.has('f') ? 'frames' : params.has('back_s') ? 'seconds' : params.get('auto') === '1' ? 'auto' : 'metres',
  eobF: 0,
  points: params.get('points') === '1',  // orbit view: draw the sparse map points (M)
  grid: params.get('grid') === '1',      // orbit view: the seabed grid and range rings (G)
  cuesHeader: null,       // the header of the frame the cues were last drawn for
  pictureShiftPx: 0,      // the trailing view's picture, moved down below the controls
  role: null,             // as the server granted it in welcome
  scene: null,            // the latest scene message
  compact: false,
  cockpit: { depth: undefined, heading: undefined, roll: undefined, pitch: undefined },  // Cockpit's data lake
  seq: 0,
  sentAt: new Map(),      // seq -> performance.now() when its view was sent
  dirty: true,            // the camera changed since the last view we sent
  limits: { max_width: 1920, max_height: 1080 },
  session: null,
  frameRate: new FrameRate(),  // frames over the last second (0 once they stop)
  clock: new ServerClock(),    // the server's clock from ping/pong: the picture's age
  linkStatus: new LinkStatus(),  // the session's state and its banner
  lastCaptureNs: null,    // the drawn picture's capture time (server Unix ns)
  pictureAgeMs: null,     // its age now
  latencyMs: null,        // view -> first frame answering it, smoothed
  stats: { framesReceived: 0, framesDrawn: 0, lastSeq: 0, lastFrameSeq: 0, errors: [] },
  // While the server renders no camera of our own (`busy`: its observers hold all the cameras it
  // renders for them): { at, seq, fallback }, when it was refused, and the seq and kind of the
  // stand-in view asked for instead ('follow' the pilot, or 'ego' when no pilot is there).
  cameraBusy: null,
};
const BUSY_RETRY_MS = 5000;  // our own camera is asked for again this long after a refusal

let pip = null;  // the picture-in-picture (below); null until it exists
const painter = new FramePainter(canvas, state.stats, (text) => showError(text), (frame) => showCues(frame.header));  // main view

// The orbit cues over the frame just drawn, from the camera that drew it (web/cues.js); other
// modes have none. The drop line always; the grid and rings with G.
function showCues(header) {
  keepVehicleClear(header);
  const hidden = header.mode === 'eob' && (header.flags & FRAME_FLAG_VEHICLE_HIDDEN) !== 0;
  if (hidden !== state.vehicleHidden) {
    state.vehicleHidden = hidden;
    showViewStatus(tracking.state);
  }
  state.cuesHeader = header;
  const cues = $('cues');
  if (cues.width !== header.width || cues.height !== header.height) {
    cues.width = header.width;
    cues.height = header.height;
  }
  const camera = header.mode === 'orbit' ? header.camera : null;
  const show = { grid: state.grid, rings: state.grid };
  const drawn = drawCues(cues.getContext('2d'), camera, show);
  $('cues-legend').hidden = camera === null;
  if (camera) setText('cues-legend', legendText(drawn, show));
  state.stats.cues = drawn && { spacing: drawn.spacing, segments: drawn.segments.length,
    drop: drawn.segments.filter((s) => s.kind === 'drop').map((s) => [s.from, s.to]),
    labels: drawn.labels.map((l) => l.text) };
}
const controls = new OrbitControls(canvas, () => {
  if (state.mode === 'orbit') state.dirty = true;
  if (state.mode === 'ego') pip?.invalidate();  // the inset shows the orbit view
  $('hud-follow').textContent = controls.following ? 'on' : 'off';
  document.querySelector('#presets button[data-action="follow"]')?.setAttribute('aria-pressed', String(controls.following));
});
const tracking = new TrackingClock();
const minimap = new Minimap($('minimap'), (x, y) => {
  // z: the ROV's, so that the orbit stays at its depth; without a scene there is no z.
  const rov = state.scene?.rov_pose?.position;
  if (!rov) return showError('no ROV position yet: the minimap cannot place a target');
  controls.set({ target: [x, y, rov[2]] });
  drawMinimap();
});
const plot = new StripPlot($('plot'), { windowS: 120, label: 'altitude', unit: 'm' });

// View modes: buttons and keys 1/2/3.
function setMode(mode, { force = false } = {}) {
  const button = document.querySelector(`#modes button[data-mode="${mode}"]`);
  if (!button || (button.disabled && !force)) return;
  // Locked by the trainer: only its view (the server refuses the others).
  if (state.locked && !force) return showError(`locked to ${state.locked.name}'s view until the trainer releases it`);
  if (!state.locked) state.followSession = 'pilot';
  state.mode = mode;
  $('mode').textContent = { ego: 'camera', eob: eobLabel(), orbit: 'orbit', follow: "pilot's view" }[mode];
  state.followMissingAt = null;
  $('eob-control').hidden = mode !== 'eob';
  $('presets').hidden = mode !== 'orbit';
  for (const b of document.querySelectorAll('#modes button[data-mode]')) {
    b.setAttribute('aria-pressed', String(b.dataset.mode === mode));
  }
  state.dirty = true;
  pip?.invalidate();
  updatePipLabel();
}
for (const b of document.querySelectorAll('#modes button[data-mode]')) b.addEventListener('click', () => setMode(b.dataset.mode));
const eobSlider = $('eob-f');
// Each unit's range (the minimum keeps the past camera out of the vehicle) and remembered value.
const EOB_UNITS = {
  metres: { min: 0.5, max: 10, step: 0.1, value: numberParam('back_m', 1.5) },
  frames: { min: 10, max: 100, step: 1, value: Math.round(numberParam('f', 40)) },
  seconds: { min: 0.5, max: 30, step: 0.5, value: numberParam('back_s', 2) },
  auto: { min: 0, max: 0, step: 1, value: 0 },
};
for (const u of Object.values(EOB_UNITS)) u.value = Math.min(u.max, Math.max(u.min, u.value));
function applyEobUnit() {
  const u = EOB_UNITS[state.eobUnit];
  Object.assign(eobSlider, { min: String(u.min), max: String(u.max), step: String(u.step) });
  eobSlider.hidden = state.eobUnit === 'auto';
  $('eob-f-value').hidden = state.eobUnit === 'auto';
  state.eobF = u.value;
  eobSlider.value = String(u.value);
  $('eob-f-value').textContent = String(u.value);
  $('eob-unit').value = state.eobUnit;
}
applyEobUnit();
function eobLabel() {
  switch (state.eobUnit) {
    case 'seconds': return `trailing, ${state.eobF} s back`;
    case 'frames': return `trailing, f = ${state.eobF}`;
    case 'auto': return 'trailing, auto';
    default: return `trailing, ${state.eobF} m back`;
  }
}
// What the view asks for: back_m, f, back_s or auto.
function eobReference() {
  switch (state.eobUnit) {
    case 'seconds': return { back_s: state.eobF };
    case 'frames': return { f: state.eobF };
    case 'auto': return { auto: true };
    default: return { back_m: state.eobF };
  }
}
eobSlider.addEventListener('input', () => {
  state.eobF = Number(eobSlider.value);
  EOB_UNITS[state.eobUnit].value = state.eobF;
  $('eob-f-value').textContent = String(state.eobF);
  $('mode').textContent = eobLabel();
  state.dirty = true;
});
$('eob-unit').addEventListener('change', () => {
  state.eobUnit = $('eob-unit').value;
  applyEobUnit();
  $('mode').textContent = eobLabel();
  state.dirty = true;
});

// Picture-in-picture (key P, the PiP button): a second connection of its own (pip.js).
// Observers need a token only where the server asks for one: the page's token goes along only
// when the page itself is an observer (a pilot's token is not an observer's).
const pageRole = params.get('role') ?? 'observer';
pip = new Pip({
  box: $('pip-box'),
  canvas: $('pip'),
  getMainMode: () => state.mode,
  controls,
  token: (pageRole === 'observer' ? params.get('token') : params.get('observer_token')) ?? undefined,
  quality,
  onError: (text) => showError(text),
});
function updatePipLabel() {
  $('pip-label').textContent = pip.mode === 'ego' ? 'camera' : 'orbit';
}
function togglePip() {
  pip.toggle();
  $('pip-toggle').setAttribute('aria-pressed', String(pip.enabled));
  updatePipLabel();
}
$('pip-toggle').addEventListener('click', togglePip);

// The replay's timeline (everyone sees it; pilot and trainer control it, and the server refuses
// anyone else; a live dive has none).
function sendPlayback(action, fields = {}) {
  if (!link.isOpen || !state.session) return showError('not connected: playback not sent');
  link.send(playback(action, fields));
  state.stats.playbackSent = (state.stats.playbackSent ?? 0) + 1;
}
// Recording from the page (pilot and trainer; issue 23): the button starts or stops it, and the
// scene's `recording` (for every client) says whether it runs.
function showRecButton(recording) {
  const b = $('rec-toggle');
  b.setAttribute('aria-pressed', String(Boolean(recording)));
  b.textContent = recording ? '■ stop rec' : '● rec';
}
$('rec-toggle').addEventListener('click', () => {
  if (!link.isOpen || !state.session) return showError('not connected: recording not started or stopped');
  link.send(record(state.scene?.recording ? 'stop' : 'start'));
});
const timeline = new Timeline({
  panel: $('playback'), time: $('playback-time'), by: $('playback-by'), scrub: $('scrub'),
  marks: $('bookmark-marks'), list: $('bookmarks'), label: $('bookmark-label'),
  add: $('bookmark-add'), jump: $('bookmark-jump'), remove: $('bookmark-remove'),
}, sendPlayback, (text) => showError(text));
for (const b of document.querySelectorAll('#playback button[data-action]')) {
  b.addEventListener('click', () => {
    if (b.dataset.action !== 'seek') return sendPlayback(b.dataset.action);
    const t = Number($('seek-t').value);
    if (!Number.isFinite(t) || t < 0) return showError(`seek: not a time: ${$('seek-t').value}`);
    sendPlayback('seek', { t });
  });
}
$('playback-speed').addEventListener('change', () => sendPlayback('speed', { speed: Number($('playback-speed').value) }));

// The ROV's heading from the latest scene (deg, 0 = east, counter-clockwise), or null.
const heading = () => {
  const h = state.scene?.rov_pose?.heading_deg;
  return Number.isFinite(h) ? h : null;
};

// Orbit presets relative to the ROV's heading: yaw is the direction from the target to the eye,
// so "back" (the eye behind the ROV) is heading + 180. Pitch 25 as after R; top looks straight
// down (89, the most the protocol allows) with the ROV's front at the top of the picture.
const PRESETS = {
  back: { yaw: 180, pitch: 25 },
  front: { yaw: 0, pitch: 25 },
  side: { yaw: 90, pitch: 25 },
  top: { yaw: 180, pitch: 89 },
};
function applyPreset(name) {
  const h = heading();
  if (h === null) return showError('no ROV heading yet: presets need a scene from the server');
  controls.set({ yaw: h + PRESETS[name].yaw, pitch: PRESETS[name].pitch });
}
for (const b of document.querySelectorAll('#presets button[data-preset]')) {
  b.addEventListener('click', () => applyPreset(b.dataset.preset));
}

// R: behind the ROV, pitch 25, 3 m, following it.
function resetCamera() {
  controls.set({ yaw: (heading() ?? 0) + 180, pitch: 25, distance: 3, target: null });
}

// F: following on -> fix the target where the ROV is now; off -> follow again.
function toggleFollow() {
  if (!controls.following) return controls.set({ target: null });
  const rov = state.scene?.rov_pose?.position;
  if (!rov) return showError('no ROV position yet: cannot fix the orbit target');
  controls.set({ target: rov });
}

// M: the sparse map points in the orbit view on/off.
function togglePoints() {
  state.points = !state.points;
  $('hud-points').textContent = state.points ? 'on' : 'off';
  document.querySelector('#presets button[data-action="points"]').setAttribute('aria-pressed', String(state.points));
  state.dirty = true;
}
$('hud-points').textContent = state.points ? 'on' : 'off';
document.querySelector('#presets button[data-action="points"]').setAttribute('aria-pressed', String(state.points));

// The trailing view draws the vehicle high in the picture (the past camera looks down at it; on
// small screens it sat under the mode bar, issue 23): there the picture moves down until the
// vehicle is below the controls above it, its bottom edge (the near seabed, behind the
// instruments line) cut off. Where the ROV is comes from the frame's own camera.
function keepVehicleClear(header) {
  let shift = 0;
  state.stats.rovOnScreen = null;
  const camera = header.mode === 'eob' ? header.camera : null;
  const c = camera && toCamera(camera, camera.p_world_rov);
  if (c && c[2] > 0.05) {
    const [u, v] = pixelOf(camera, c);
    const W = window.innerWidth, H = window.innerHeight;
    const scale = Math.min(W / header.width, H / header.height);  // object-fit: contain
    const x = (W - header.width * scale) / 2 + u * scale;
    const y = (H - header.height * scale) / 2 + v * scale;
    const r = 0.12 * header.height * scale;  // about the vehicle's half size at 1.5 m back
    let bottom = 0;
    for (const el of document.querySelectorAll('#hud, #top-right > :not([hidden]):not(#toast), #clients-panel:not([hidden])')) {
      const b = el.getBoundingClientRect();
      if (b.width > 0 && b.left < x + r && b.right > x - r) bottom = Math.max(bottom, b.bottom);
    }
    shift = Math.min(0.45 * H, Math.max(0, bottom + 6 - (y - r)));
    // Small moves of the vehicle do not make the picture jump.
    if (Math.abs(shift - state.pictureShiftPx) <= 6 && shift > 0) shift = state.pictureShiftPx;
    state.stats.rovOnScreen = { x, y: y + shift, r };
  }
  if (shift !== state.pictureShiftPx) {
    state.pictureShiftPx = shift;
    for (const el of [canvas, $('cues')]) el.style.top = `${shift}px`;
  }
}

// G: the seabed grid and range rings over the orbit view (drawn by the page: no new render).
function toggleGrid() {
  state.grid = !state.grid;
  document.querySelector('#presets button[data-action="grid"]').setAttribute('aria-pressed', String(state.grid));
  if (state.cuesHeader) showCues(state.cuesHeader);
}
document.querySelector('#presets button[data-action="grid"]').setAttribute('aria-pressed', String(state.grid));

const helpOverlay = $('help-overlay');
renderHelp(helpOverlay);
// Trainer: bring the class to this view, or lock it there (the server's push_view); observers
// take a pushed view and, locked, follow the trainer until released.
$('push-view').addEventListener('click', () => link.send(pushView()));
$('lock-class').addEventListener('click', () => {
  const locking = $('lock-class').getAttribute('aria-pressed') !== 'true';
  link.send(pushView(locking ? { lock: true } : { release: true }));
  $('lock-class').setAttribute('aria-pressed', String(locking));
  $('lock-class').textContent = locking ? 'release' : 'lock';
});
function onPushedView(msg) {
  if (msg.released) {
    if (state.locked?.from !== msg.from) return;
    state.locked = null;
    showError('the trainer released the class: your own view again');
    setMode(state.lockedFrom ?? 'orbit');
    return;
  }
  const v = msg.view ?? {};
  controls.set({ yaw: v.yaw, pitch: v.pitch, distance: v.distance, target: v.target ?? null });
  if (Number.isFinite(v.fov)) controls.fov = v.fov;
  if (msg.lock) {
    if (!state.locked) state.lockedFrom = ['orbit', 'ego', 'eob'].includes(v.mode) ? v.mode : 'orbit';
    state.locked = { from: msg.from, name: msg.name };
    state.followSession = msg.from;
    setMode('follow', { force: true });
  } else {
    state.locked = null;
    setMode(['orbit', 'ego', 'eob'].includes(v.mode) ? v.mode : 'orbit');
  }
  state.stats.pushed = (state.stats.pushed ?? 0) + 1;
  $('mode').textContent = msg.lock ? `${msg.name}'s view (locked)` : $('mode').textContent;
}

// Pilot and trainer: who is connected and what each views (the server's `clients` message).
$('clients-toggle').addEventListener('click', () => {
  const on = $('clients-panel').hidden;
  $('clients-panel').hidden = !on;
  $('clients-toggle').setAttribute('aria-pressed', String(on));
});
function showClients(clients) {
  if (!Array.isArray(clients)) return;
  state.clients = clients;
  const body = $('clients-list');
  body.replaceChildren(...clients.map((c) => {
    const tr = document.createElement('tr');
    const views = c.mode === 'follow' ? `follows ${c.follows === 'pilot' ? 'the pilot' : `session ${c.follows}`}`
      : { orbit: 'orbit', ego: 'camera', eob: 'trailing' }[c.mode] ?? '–';
    for (const text of [`${c.name}${c.session === state.session ? ' (you)' : ''}`, c.role, views]) {
      const td = document.createElement('td');
      td.textContent = text;  // names are the clients' own words: text, never HTML
      tr.append(td);
    }
    return tr;
  }));
}

// Touch users have no keys: buttons for what the keys do (issue 23).
$('help-toggle').addEventListener('click', () => { helpOverlay.hidden = !helpOverlay.hidden; });
$('details-toggle').addEventListener('click', () => {
  const on = !$('hud').classList.contains('details');
  $('hud').classList.toggle('details', on);
  $('details-toggle').setAttribute('aria-pressed', String(on));
});
for (const [action, run] of [['reset', () => resetCamera()], ['follow', () => toggleFollow()], ['points', () => togglePoints()], ['grid', () => toggleGrid()]]) {
  document.querySelector(`#presets button[data-action="${action}"]`).addEventListener('click', run);
}
bindKeys(window, {
  'mode-orbit': () => setMode('orbit'),
  'mode-ego': () => setMode('ego'),
  'mode-eob': () => setMode('eob'),
  'mode-follow': () => setMode('follow'),
  pip: togglePip,
  'yaw-left': () => controls.orbitBy(5, 0),    // as a drag to the left
  'yaw-right': () => controls.orbitBy(-5, 0),
  'pitch-up': () => controls.orbitBy(0, 5),
  'pitch-down': () => controls.orbitBy(0, -5),
  'zoom-in': () => controls.zoom(1 / 1.2),
  'zoom-out': () => controls.zoom(1.2),
  reset: resetCamera,
  follow: toggleFollow,
  points: togglePoints,
  grid: toggleGrid,
  help: () => { helpOverlay.hidden = !helpOverlay.hidden; },
  close: () => { helpOverlay.hidden = true; },
});

// Compact: ?compact=1, or a viewport under 520 px wide (Cockpit's IFrame widget).
const narrow = window.matchMedia('(max-width: 519px)');
function applyCompact() {
  state.compact = params.get('compact') === '1' || narrow.matches;
  document.body.classList.toggle('compact', state.compact);
  drawMinimap();
  plot.draw();
}
narrow.addEventListener('change', applyCompact);

// Cockpit: depth, heading, roll and pitch from its data lake, shown beside our altitude, and a
// pilot's page forwards them to the server as `telemetry` (used when the server was started with
// --telemetry page: world up from the attitude, metres from the depth; docs/TELEMETRY.md).
const inCockpit = listenToCockpit(
  {
    depth: params.get('depthVar') || 'Depth',
    heading: params.get('headingVar') || 'Heading',
    roll: params.get('rollVar') || 'Roll',
    pitch: params.get('pitchVar') || 'Pitch',
  },
  (name, value) => {
    state.cockpit[name] = value;
    if (name === 'depth' || name === 'heading') setText(`hud-${name}`, lakeValue(value));
    sendTelemetrySoon();
  });

// At most 10 messages a second, only from the pilot, only values that are numbers.
let telemetryTimer = null;
function sendTelemetrySoon() {
  if (telemetryTimer !== null) return;
  telemetryTimer = setTimeout(() => {
    telemetryTimer = null;
    if (state.role !== 'pilot' || !state.takesTelemetry) return;
    const n = (v) => (typeof v === 'number' && Number.isFinite(v) ? v : undefined);
    const { depth, heading, roll, pitch } = state.cockpit;
    const fields = { depth_m: n(depth) };
    if (n(heading) !== undefined && n(roll) !== undefined && n(pitch) !== undefined) {
      Object.assign(fields, { roll_deg: roll, pitch_deg: pitch, yaw_deg: heading });
    }
    if (fields.depth_m !== undefined || fields.yaw_deg !== undefined) link.send(telemetry(fields));
  }, 100);
}
for (const row of document.querySelectorAll('#hud tr.cockpit')) row.hidden = !inCockpit;

window.egoexo = { state, controls, stats: state.stats, minimap, plot, pip, link: () => link, onText: (text) => onText(text) };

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

// The stand-in while our own camera is refused: the pilot's view, or the ROV's camera.
function sendFallbackView(fallback) {
  state.seq = (state.seq + 1) >>> 0;
  state.cameraBusy.seq = state.seq;
  state.cameraBusy.fallback = fallback;
  link.send(view(fallback === 'follow' ? { seq: state.seq, mode: 'follow', session: 'pilot', max_fps: 30 }
    : { seq: state.seq, mode: 'ego', max_fps: 30 }));
  showCameraBusy();
}

function showCameraBusy() {
  const box = $('camera-busy');
  box.hidden = state.cameraBusy === null;
  if (state.cameraBusy === null) return;
  const shown = state.cameraBusy.fallback === 'follow' ? 'the pilot\'s view' : 'the ROV\'s camera';
  box.textContent = `All ${state.limits.max_cameras ?? ''} observer cameras of the server are in use: ` +
    `showing ${shown}; your own view is asked for again every ${BUSY_RETRY_MS / 1000} s`;
}

function sendView() {
  if (!link.isOpen || !state.session) return;
  // Refused lately: keep the stand-in until the retry is due (the camera change stays pending).
  const ownCamera = state.mode === 'orbit' || state.mode === 'eob';
  if (state.cameraBusy && ownCamera && performance.now() - state.cameraBusy.at < BUSY_RETRY_MS) return;
  const [width, height] = viewSize();
  state.seq = (state.seq + 1) >>> 0;
  state.sentAt.set(state.seq, performance.now());
  if (state.sentAt.size > 256) state.sentAt.delete(state.sentAt.keys().next().value);
  link.send(view(state.mode === 'ego' ? { seq: state.seq, mode: 'ego', max_fps: 30 }
    : state.mode === 'follow' ? { seq: state.seq, mode: 'follow', session: state.followSession ?? 'pilot', max_fps: 30 }
    : state.mode === 'eob' ? { seq: state.seq, mode: 'eob', quality, max_fps: 30,
      ...eobReference() }
    : {
      seq: state.seq, mode: 'orbit', yaw: controls.yaw, pitch: controls.pitch,
      distance: controls.distance, target: controls.target, fov: controls.fov,
      width, height, quality, max_fps: 30, points: state.points,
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
  state.frameRate.add(now);
  state.lastCaptureNs = frame.header.captureTimeNs;
  // The age at arrival, for the tests: within a few ms of the header's sent - capture on loopback.
  state.stats.arrivalAgeMs = state.clock.ageMs(frame.header.captureTimeNs, now);
  state.stats.headerAgeMs = (frame.header.sentNs - frame.header.captureTimeNs) / 1e6;
  state.stats.framesReceived++;
  // A frame answering a view sent after the stand-in: the server renders our own camera again.
  if (state.cameraBusy && frame.header.seq > state.cameraBusy.seq) {
    state.cameraBusy = null;
    showCameraBusy();
  }
  state.stats.lastFrameSeq = frame.header.seq;
  $('hud-render').textContent = frame.header.renderMs.toFixed(1);
  const reduced = (frame.header.flags & FRAME_FLAG_REDUCED) !== 0;  // dynamic resolution (issue 24)
  $('hud-size').textContent = `${frame.header.width}×${frame.header.height}${reduced ? ' (reduced while moving)' : ''}, ${(frame.jpeg.byteLength / 1024).toFixed(0)} KB`;
  if (reduced) state.stats.reducedFrames = (state.stats.reducedFrames ?? 0) + 1;
  painter.show(frame);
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
      state.linkStatus.welcomed(performance.now());
      showLink();
      // After a reconnect too: the mode and the camera are still in `state` and `controls`,
      // and the next tick sends them as this session's first view.
      state.session = msg.session;
      state.limits = msg.limits;
      state.cameraBusy = null;  // a new session: our own camera is asked for first
      if (state.locked) {  // a lock ends with its session; a class still locked says so next
        state.locked = null;
        setMode(state.lockedFrom ?? 'orbit');
      }
      showCameraBusy();
      state.role = msg.role;
      state.takesTelemetry = msg.takes_telemetry === true;
      state.stats.welcomes = (state.stats.welcomes ?? 0) + 1;  // sessions so far (ids restart with the server)
      setText('hud-session', msg.session ?? NONE);
      setText('hud-role', msg.role ?? NONE);
      timeline.update(state.scene, state.role);
      $('clients-toggle').hidden = !['pilot', 'trainer'].includes(msg.role);
      $('push-view').hidden = $('lock-class').hidden = msg.role !== 'trainer';
      $('rec-toggle').hidden = msg.can_record !== true;
      if ($('clients-toggle').hidden) $('clients-panel').hidden = true;
      // A pilot has no pilot to follow (its own view is the one followed).
      $('modes').querySelector('button[data-mode="follow"]').hidden = msg.role === 'pilot';
      if (msg.role === 'pilot' && state.mode === 'follow') setMode('orbit');
      state.dirty = true;
      break;
    case 'scene':
      onScene(msg);
      break;
    case 'clients':
      showClients(msg.clients);
      break;
    case 'pushed_view':
      onPushedView(msg);
      break;
    case 'pong':
      if (typeof msg.t === 'number') {
        $('hud-rtt').textContent = (performance.now() - msg.t).toFixed(1);
        state.clock.addPong(msg.t, msg.server_time_ns, performance.now());
      }
      break;
    case 'error':
      state.stats.errors.push(msg);
      if (msg.code === 'forbidden' && !state.session) {  // the hello was refused: a banner that stays
        state.linkStatus.refused(msg.message, performance.now());
        showLink();
        break;
      }
      if (msg.code === 'busy') {  // our camera was refused: a stand-in, and a notice, not a toast
        state.cameraBusy = { at: performance.now(), seq: 0, fallback: null };
        sendFallbackView('follow');
        state.dirty = true;  // our own view goes out again once the retry is due
        break;
      }
      if (msg.code === 'not_found' && state.mode === 'follow' && !state.cameraBusy) {
        // No pilot yet: say so once, and ask again every few seconds (follow mode's own retry).
        if (state.followMissingAt === null) showError('no pilot is connected: the pilot\'s view starts when one is');
        state.followMissingAt = performance.now();
        break;
      }
      if (msg.code === 'not_found' && state.cameraBusy?.fallback === 'follow') {
        sendFallbackView('ego');  // no pilot to follow
        break;
      }
      showError(`server: ${msg.message} (${msg.code})`);
      break;
    default:
      break;
  }
}

// The instruments line and the alarms, at every scene message (issue 23).
function showInstruments(msg) {
  for (const f of instrumentFields(msg, state.cockpit.depth)) setText(`inst-${f.id}`, f.text);
  const now = alarms(msg, pageClearanceM);
  state.alarms = now.map((a) => a.id);
  const box = $('alarm');
  box.hidden = now.length === 0;
  box.textContent = now.map((a) => a.text).join(' · ');
  document.body.classList.toggle('alarm', now.length > 0);
  // For the tests: what each scene said and what the page showed at once (the last 64).
  state.stats.alarmLog = [...(state.stats.alarmLog ?? []).slice(-63),
    { version: msg.version, clearance: msg.alarm?.clearance === true, shown: !box.hidden, altitude: msg.altitude_m }];
}

// Every field but rov_pose may be missing (older servers, no tracker): those show "–".
function showViewStatus(trackingState) {
  const text = viewStatus(trackingState, tracking.text(performance.now()), state.vehicleHidden === true);
  $('view-status').hidden = text === null;
  if (text !== null) setText('view-status', text);
}

function onScene(msg) {
  const pose = msg.rov_pose;
  if (!pose || !Array.isArray(pose.position)) return showError('scene without rov_pose.position');
  const first = state.scene === null;
  state.scene = msg;
  controls.rovPosition = pose.position;
  if (first && !params.has('yaw') && Number.isFinite(pose.heading_deg)) {  // start behind the vehicle
    controls.yaw = (pose.heading_deg + 180 + 360) % 360;
    state.dirty = true;
  }
  for (const b of document.querySelectorAll('#presets button[data-preset]')) b.disabled = heading() === null;
  setText('hud-clients', Number.isFinite(msg.clients) ? String(msg.clients) : NONE);
  // A replayed recording's clock, the same for every client (hidden on a live dive).
  timeline.update(msg, state.role);
  showRecButton(msg.recording);
  tracking.update(msg.tracking_state, performance.now());
  setText('hud-tracking', tracking.text(performance.now()));
  setText('hud-altitude', num(msg.altitude_m, 2, 'm'));
  setText('hud-scale', scaleText(msg.scale));
  $('hud-scale').title = msg.scale
    ? `confidence ${num(msg.scale.confidence, 2)}, ${msg.scale.samples} samples; up from ${msg.world_up_source ?? '?'}`
    : '';
  $('hud-error-row').hidden = !msg.estimate_error;
  setText('hud-error', errorText(msg.estimate_error));
  showViewStatus(msg.tracking_state);
  showInstruments(msg);
  // Shown once the server has them (ground fusion, SLAM); until then marked unavailable.
  const inliers = msg.ground?.metrics?.inlier_fraction;
  setText('hud-inliers', typeof inliers === 'number' ? `${(100 * inliers).toFixed(1)} %` : 'n/a');
  $('hud-inliers').classList.toggle('unavailable', typeof inliers !== 'number');
  setText('hud-mappoints', typeof msg.map_points === 'number' ? String(msg.map_points) : 'n/a');
  $('hud-mappoints').classList.toggle('unavailable', typeof msg.map_points !== 'number');
  $('hud-altitude').title = msg.altitude_source ? `above the seabed, from: ${msg.altitude_source}` : '';
  if (Number.isFinite(msg.altitude_m) && Number.isFinite(msg.capture_time_ns)) {
    plot.add(msg.capture_time_ns / 1e9, msg.altitude_m);
    $('plot-note').hidden = true;
  }
  if (msg.past_paths !== undefined) {
    try {
      minimap.applyPast(msg.past_paths);
    } catch (e) {
      showError(`bad past_paths from the server: ${e.message}`);
    }
  }
  if (msg.trajectory !== undefined) {
    try {
      minimap.apply(msg.trajectory);
      $('minimap-note').hidden = true;
    } catch (e) {
      showError(`bad trajectory from the server: ${e.message}`);
    }
  }
  drawMinimap();
  plot.draw();
}

function drawMinimap() {
  minimap.upLabel = state.scene?.rov_pose?.heading_reference === 'north' ? 'N' : 'map ↑';
  minimap.draw(state.scene?.rov_pose?.position ?? null, heading(), controls.target);
}

// The link to the server (link.js); while it is down, a banner counts down to the next try (the
// HUD's link row says it too).
const link = new Link({
  // Pilot and trainer: the token the server printed.
  hello: () => hello(params.get('role') ?? 'observer', params.get('name') ?? 'browser',
    params.get('token') ?? undefined),
  onText: (text) => onText(text),
  onFrame: (data) => onFrame(data),
  onChange: (linkState, closeReason) => {
    const now = performance.now();
    if (linkState === 'connecting') state.linkStatus.connecting(now);
    if (linkState === 'open') state.linkStatus.opened(now);
    if (linkState === 'lost') {
      state.session = null;
      state.stats.disconnects = (state.stats.disconnects ?? 0) + 1;
      state.linkStatus.lost(closeReason, link.retryAt, now);
    }
    showLink();
  },
});

// The link as it is, four times a second: the HUD's link row, a banner for as long as the page
// is not live (refused, closed, lost, no session), the frame rate (0 once frames stop) and the
// picture's age, with a red edge when it is stale (issue 23).
function showLink() {
  const now = performance.now();
  const status = state.linkStatus;
  $('hud-link').textContent = status.text(now);
  const text = status.banner(now);
  const banner = $('banner');
  banner.hidden = text === null;
  if (text !== null) banner.textContent = text;
  banner.dataset.state = status.state;
  $('hud-fps').textContent = String(state.frameRate.fps(now));
  state.pictureAgeMs = state.lastCaptureNs === null ? null : state.clock.ageMs(state.lastCaptureNs, now);
  const paused = state.scene?.playback?.playing === false;
  const stale = !status.ok || (state.pictureAgeMs !== null && state.pictureAgeMs > STALE_AFTER_MS && !paused);
  $('hud-age').textContent = state.pictureAgeMs === null ? '–' : ageText(state.pictureAgeMs) + (paused ? ' (paused)' : '');
  $('hud-age-row').classList.toggle('alert', stale);
  canvas.classList.toggle('stale', stale);
  state.stats.stale = stale;
}
function ageText(ms) {
  return ms < 10000 ? `${Math.max(0, ms).toFixed(0)} ms` : `${(ms / 1000).toFixed(0)} s`;
}
setInterval(showLink, 250);

{
  const v = {};
  for (const key of ['yaw', 'pitch', 'distance']) if (params.has(key)) v[key] = numberParam(key, controls[key]);
  controls.set(v);
  controls.fov = Math.min(120, Math.max(10, numberParam('fov', controls.fov)));
}
window.addEventListener('resize', () => { state.dirty = true; pip.invalidate(); });
setInterval(() => {
  link.send(ping(performance.now()));
  setText('hud-tracking', tracking.text(performance.now()));  // the "lost for N s" clock
  showViewStatus(tracking.state);
  $('hud-latency').textContent = state.latencyMs === null ? '–' : state.latencyMs.toFixed(1);
  if (state.mode === 'follow' && state.followMissingAt !== null && performance.now() - state.followMissingAt > 4000) {
    state.dirty = true;  // ask again: a pilot may have connected
  }
}, 1000);
// Views go out at most once per display frame, and only when the camera changed.
(function tick() {
  if (state.dirty) sendView();
  pip.tick();
  requestAnimationFrame(tick);
})();
setMode(state.mode);
applyCompact();
if (badParams.length) showError(`ignored URL parameters: ${badParams.join(', ')}`);
link.start();
