// Keyboard shortcuts and the help overlay that lists them. One table (KEYS) drives both, so
// that the help cannot drift from what the keys do. Angles in degrees, distances in metres.

// action: the name app.js binds a handler to; keys: KeyboardEvent.key values (layout-aware, so
// `?` and `+` work whatever key produces them); label: what the help overlay says.
export const KEYS = [
  { action: 'mode-orbit', keys: ['1'], label: 'orbit view' },
  { action: 'mode-ego', keys: ['2'], label: "the ROV's camera" },
  { action: 'mode-eob', keys: ['3'], label: 'trailing view (past camera frame)' },
  { action: 'mode-follow', keys: ['4'], label: "the pilot's view (exactly what the pilot sees)" },
  { action: 'pip', keys: ['p', 'P'], label: 'picture-in-picture on/off (the camera beside orbit or trailing, orbit beside the camera)', show: 'P' },
  { action: 'yaw-left', keys: ['ArrowLeft'], label: 'orbit left 5°', show: '←' },
  { action: 'yaw-right', keys: ['ArrowRight'], label: 'orbit right 5°', show: '→' },
  { action: 'pitch-up', keys: ['ArrowUp'], label: 'look from 5° higher', show: '↑' },
  { action: 'pitch-down', keys: ['ArrowDown'], label: 'look from 5° lower', show: '↓' },
  // `=` is `+` without shift on US layouts; `_` is `-` with shift.
  { action: 'zoom-in', keys: ['+', '='], label: 'zoom in', show: '+' },
  { action: 'zoom-out', keys: ['-', '_'], label: 'zoom out', show: '−' },
  { action: 'reset', keys: ['r', 'R'], label: 'reset the orbit camera (behind the ROV, pitch 25°, 3 m)', show: 'R' },
  { action: 'points', keys: ['m', 'M'], label: 'map points in the orbit view on/off', show: 'M' },
  { action: 'grid', keys: ['g', 'G'], label: 'the seabed grid and range rings in the orbit view on/off', show: 'G' },
  { action: 'follow', keys: ['f', 'F'], label: 'follow the ROV on/off (off: orbit the point where it is now)', show: 'F' },
  { action: 'help', keys: ['?'], label: 'this help' },
  { action: 'close', keys: ['Escape'], label: 'close this help', show: 'Esc' },
];

export const GESTURES = [
  ['drag', 'orbit'],
  ['wheel / pinch', 'zoom'],
  ['right-drag / shift-drag / two fingers', 'pan (follow off)'],
  ['double-click', 'back to the ROV (follow on)'],
  ['click on the minimap', 'orbit that point (follow off)'],
];

// True when the key is meant for a form control or text, not for us.
export function isTyping(event) {
  const el = event.target;
  if (!(el instanceof Element)) return false;
  if (el.isContentEditable) return true;
  if (el instanceof HTMLTextAreaElement || el instanceof HTMLSelectElement) return true;
  if (!(el instanceof HTMLInputElement)) return false;
  // A slider (the trailing view's f) takes only the arrows and paging keys: `1` there still
  // switches the mode. Buttons-like inputs take none of ours; text-like inputs take every key.
  if (el.type === 'range') return /^(Arrow|Page|Home$|End$)/.test(event.key);
  return !['button', 'checkbox', 'radio', 'submit', 'reset', 'color', 'file', 'image'].includes(el.type);
}

// Calls handlers[action]() for each key press in KEYS. Presses with Ctrl, Alt or Meta are left
// to the browser (Ctrl+R must still reload), as are presses while typing in an input.
export function bindKeys(target, handlers) {
  const byKey = new Map();
  for (const k of KEYS) for (const key of k.keys) byKey.set(key, k.action);
  for (const k of KEYS) {
    if (!handlers[k.action]) throw new Error(`no handler for key action '${k.action}'`);
  }
  target.addEventListener('keydown', (e) => {
    if (e.ctrlKey || e.altKey || e.metaKey || isTyping(e)) return;
    const action = byKey.get(e.key);
    if (!action) return;
    e.preventDefault();  // arrows would scroll, `?` could start a find-as-you-type
    handlers[action]();
  });
}

// Fills the help overlay's element from the tables above: one table of keys, one of gestures.
export function renderHelp(element) {
  const table = (rows) => {
    const t = document.createElement('table');
    for (const [head, what] of rows) {
      const tr = t.insertRow();
      const th = document.createElement('th');
      th.append(head);
      tr.append(th);
      tr.insertCell().textContent = what;
    }
    return t;
  };
  const kbd = (text) => Object.assign(document.createElement('kbd'), { textContent: text });
  const h2 = (text) => Object.assign(document.createElement('h2'), { textContent: text });
  element.replaceChildren(
    h2('Keys'), table(KEYS.map((k) => [kbd(k.show ?? k.keys[0]), k.label])),
    h2('Gestures'), table(GESTURES));
}
