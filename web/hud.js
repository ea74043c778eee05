// Formatting for the HUD. Every field the server or Cockpit may leave out shows "–" rather
// than "undefined" or "NaN", so that an older server or a missing sensor reads as "no data".

export const NONE = '–';

export function setText(id, text) {
  const el = document.getElementById(id);
  if (!el) throw new Error(`the page has no #${id}`);
  el.textContent = text;
}

// A number with `digits` decimals and an optional unit, or "–" for anything not finite.
export function num(value, digits, unit = '') {
  if (typeof value !== 'number' || !Number.isFinite(value)) return NONE;
  return unit ? `${value.toFixed(digits)} ${unit}` : value.toFixed(digits);
}

// A value from Cockpit's data lake (number, string or boolean): numbers to at most 2 decimals
// without trailing zeros (12.3 stays "12.3"), the rest as text.
export function lakeValue(value) {
  if (value === undefined || value === null) return NONE;
  if (typeof value === 'number') return Number.isFinite(value) ? String(Number(value.toFixed(2))) : NONE;
  return String(value);
}

// The tracking state ("tracking", "lost", ...) and, once lost, for how long. The loss time is
// this page's clock at the first scene that said "lost" (the scene is sent only on changes, so
// the server's capture times would stop while nothing changes).
export class TrackingClock {
  constructor() {
    this.state = undefined;
    this.lostSinceMs = null;  // performance.now() when "lost" was first seen
  }

  update(state, nowMs) {
    if (state === 'lost' && this.state !== 'lost') this.lostSinceMs = nowMs;
    if (state !== 'lost') this.lostSinceMs = null;
    this.state = state;
  }

  text(nowMs) {
    if (typeof this.state !== 'string' || this.state === '') return NONE;
    if (this.state === 'lost' && this.lostSinceMs !== null) {
      return `lost for ${Math.floor((nowMs - this.lostSinceMs) / 1000)} s`;
    }
    return this.state;
  }
}

// The scene world's scale (docs/TELEMETRY.md): metres per SLAM unit and its source, or "SLAM
// units" when nothing gives it; "settling" until the map's world is fixed, "stale" when the
// telemetry stopped (the scale holds).
export function scaleText(scale) {
  if (!scale || typeof scale.value !== 'number') return NONE;
  const value = scale.source === 'none' ? 'SLAM units' : `${scale.value.toFixed(3)} m/unit`;
  const source = scale.source === 'none' ? '' : ` · ${scale.source}`;
  return `${value}${source}${scale.fixed ? '' : ' · settling'}${scale.stale ? ' · stale' : ''}`;
}

// The demo's estimate against its truth: position, heading, scale.
export function errorText(error) {
  if (!error) return NONE;
  return `${num(error.position_m, 2, 'm')} · ${num(error.heading_deg, 1, '°')} · ${num(error.scale_percent, 1, '%')}`;
}

// What the view says over itself when the pose is not tracked (the views then hold the last
// tracked pose, or have none): null while tracking.
// `vehicleHidden`: the trailing frame shown has no vehicle drawn (not far enough back yet).
export function viewStatus(state, trackingText, vehicleHidden = false) {
  if (vehicleHidden) return 'trailing view: not far enough back yet to see the vehicle from behind (it is drawn once the buffer reaches back far enough)';
  if (state === 'lost') return `SLAM ${trackingText}: the views show the last tracked pose`;
  if (state === 'initializing') return 'SLAM initialising: no pose yet, the views wait for the first map';
  return null;
}
