// A top-down map of the dive: the trajectory, the ROV and its heading, and the fixed orbit
// target when the camera does not follow the ROV. World frame: x east, y north, z up, metres;
// on the canvas north is up. The view fits the trajectory's bounds with equal scales on x and y.
// A click picks a world (x, y) point.
import { beginPanel } from './panel_canvas.js';

const MARGIN_PX = 12;      // kept clear around the fitted bounds
const MIN_SPAN_M = 4;      // the smallest span shown, so that a hovering ROV is not a blur

export class Minimap {
  // canvas: the <canvas>; onPick(x, y): called with world metres on a click.
  constructor(canvas, onPick) {
    this.canvas = canvas;
    this.ctx = canvas.getContext('2d');
    this.points = [];       // [[x, y, z], ...] metres, the whole trajectory so far
    this.pastPaths = [];    // the earlier SLAM maps' paths, placed in this world (dimmed)
    this.transform = null;  // {cx, cy, scale (px per m), w, h} of the last drawing, in CSS px
    canvas.addEventListener('click', (e) => {
      const r = canvas.getBoundingClientRect();
      const p = this.toWorld(e.clientX - r.left, e.clientY - r.top);
      if (p) onPick(p[0], p[1]);
    });
  }

  // Applies a scene's `trajectory` {start, points}: points replace the array from index start
  // on (start 0: the whole trajectory). Throws on a malformed message or a gap (start beyond
  // the points we have: a message was missed), leaving the array as it was.
  apply(trajectory) {
    const { start, points } = trajectory ?? {};
    if (!Number.isInteger(start) || start < 0 || !Array.isArray(points)) {
      throw new Error('trajectory needs an integer start >= 0 and an array of points');
    }
    if (start > this.points.length) {
      throw new Error(`trajectory starts at ${start} but only ${this.points.length} points arrived before`);
    }
    for (const p of points) {
      if (!Array.isArray(p) || p.length < 2 || !p.every(Number.isFinite)) {
        throw new Error(`trajectory point ${JSON.stringify(p)} is not [x, y, z] in metres`);
      }
    }
    this.points.length = start;
    for (const p of points) this.points.push(p);
  }

  // A scene's `past_paths`: the earlier maps' paths, replacing what came before. Throws on a
  // malformed one.
  applyPast(paths) {
    if (!Array.isArray(paths) || !paths.every((p) => Array.isArray(p) &&
        p.every((q) => Array.isArray(q) && q.length === 3 && q.every(Number.isFinite)))) {
      throw new Error('past_paths must be arrays of [x, y, z] points in metres');
    }
    this.pastPaths = paths;
  }

  // Canvas CSS pixels -> world [x, y] metres, or null before the first drawing.
  toWorld(px, py) {
    const t = this.transform;
    if (!t) return null;
    return [t.cx + (px - t.w / 2) / t.scale, t.cy - (py - t.h / 2) / t.scale];
  }

  // rov: [x, y, z] or null; headingDeg: the ROV's heading (0 = east, counter-clockwise, as
  // atan2 of its forward axis); target: the fixed orbit target or null.
  draw(rov, headingDeg, target) {
    const ctx = this.ctx;
    const size = beginPanel(this.canvas, ctx);
    if (!size) return;  // hidden (compact mode)
    const { w, h } = size;

    // Bounds of the trajectory and the ROV (and the target, so that it stays in view).
    let [x0, y0, x1, y1] = [Infinity, Infinity, -Infinity, -Infinity];
    const grow = (p) => {
      x0 = Math.min(x0, p[0]); x1 = Math.max(x1, p[0]);
      y0 = Math.min(y0, p[1]); y1 = Math.max(y1, p[1]);
    };
    this.points.forEach(grow);
    for (const path of this.pastPaths) path.forEach(grow);
    if (rov) grow(rov);
    if (target) grow(target);
    if (x0 === Infinity) { this.transform = null; return; }
    const span = Math.max(MIN_SPAN_M, x1 - x0, y1 - y0);
    const scale = Math.min(w, h) - 2 * MARGIN_PX > 0 ? (Math.min(w, h) - 2 * MARGIN_PX) / span : 1;
    const t = { cx: (x0 + x1) / 2, cy: (y0 + y1) / 2, scale, w, h };
    this.transform = t;
    const px = (p) => [w / 2 + (p[0] - t.cx) * scale, h / 2 - (p[1] - t.cy) * scale];

    // Scale bar: the largest of 1, 2, 5 x 10^n metres under a third of the width.
    const raw = (w / 3) / scale;
    const pow = 10 ** Math.floor(Math.log10(raw));
    const bar = [5, 2, 1].map((m) => m * pow).find((m) => m <= raw) ?? pow;
    ctx.strokeStyle = 'rgba(223, 233, 238, 0.6)';
    ctx.fillStyle = 'rgba(223, 233, 238, 0.8)';
    ctx.lineWidth = 1;
    ctx.beginPath();
    ctx.moveTo(8, h - 8); ctx.lineTo(8 + bar * scale, h - 8);
    ctx.stroke();
    ctx.font = '10px system-ui, sans-serif';
    ctx.fillText(`${bar} m`, 8, h - 12);
    // Up is world +y: north only when the world's heading came from the compass.
    ctx.textAlign = 'right';
    ctx.fillText(this.upLabel ?? 'N', w - 6, 14);
    ctx.textAlign = 'left';

    for (const path of this.pastPaths) {  // earlier maps: dimmed, as in the 3D views
      if (path.length < 2) continue;
      ctx.strokeStyle = 'rgba(140, 120, 100, 0.8)';
      ctx.lineWidth = 1;
      ctx.beginPath();
      path.forEach((p, i) => (i ? ctx.lineTo(...px(p)) : ctx.moveTo(...px(p))));
      ctx.stroke();
    }
    if (this.points.length > 1) {
      ctx.strokeStyle = '#5fc8e8';
      ctx.lineWidth = 1.5;
      ctx.beginPath();
      this.points.forEach((p, i) => (i ? ctx.lineTo(...px(p)) : ctx.moveTo(...px(p))));
      ctx.stroke();
    }
    if (target) {  // the fixed orbit target: a cross
      const [tx, ty] = px(target);
      ctx.strokeStyle = '#f2c14e';
      ctx.lineWidth = 2;
      ctx.beginPath();
      ctx.moveTo(tx - 5, ty - 5); ctx.lineTo(tx + 5, ty + 5);
      ctx.moveTo(tx - 5, ty + 5); ctx.lineTo(tx + 5, ty - 5);
      ctx.stroke();
    }
    if (rov) {  // the ROV: a triangle pointing along its heading (canvas y points down)
      const [rx, ry] = px(rov);
      const a = ((headingDeg ?? 0) * Math.PI) / 180;
      const at = (r, da) => [rx + r * Math.cos(a + da), ry - r * Math.sin(a + da)];
      ctx.fillStyle = '#ff7a45';
      ctx.beginPath();
      ctx.moveTo(...at(9, 0));
      ctx.lineTo(...at(6, 2.5));
      ctx.lineTo(...at(6, -2.5));
      ctx.closePath();
      ctx.fill();
    }
  }
}
