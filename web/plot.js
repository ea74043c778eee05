// A strip chart of one value over the last `windowS` seconds (the altitude above the seabed,
// metres). Times are the scene's capture times in seconds, so the chart shows the dive's time
// base, not the page's.
import { beginPanel } from './panel_canvas.js';

export class StripPlot {
  constructor(canvas, { windowS = 120, label = '', unit = '' } = {}) {
    this.canvas = canvas;
    this.ctx = canvas.getContext('2d');
    this.windowS = windowS;
    this.label = label;
    this.unit = unit;
    this.samples = [];  // [tS, value], oldest first
  }

  // Adds a sample; a time going backwards (a restarted server) starts the chart again.
  add(tS, value) {
    if (!Number.isFinite(tS) || !Number.isFinite(value)) return;
    const last = this.samples.at(-1);
    if (last && tS < last[0]) this.samples = [];
    this.samples.push([tS, value]);
    while (this.samples[0][0] < tS - this.windowS) this.samples.shift();
  }

  draw() {
    const ctx = this.ctx;
    const size = beginPanel(this.canvas, ctx);
    if (!size) return;  // hidden (compact mode)
    const { w, h } = size;
    ctx.font = '10px system-ui, sans-serif';
    ctx.fillStyle = 'rgba(223, 233, 238, 0.8)';
    ctx.fillText(`${this.label}, last ${Math.round(this.windowS / 60)} min`, 6, 12);
    if (this.samples.length === 0) return;

    const values = this.samples.map((s) => s[1]);
    let lo = Math.min(...values);
    let hi = Math.max(...values);
    if (hi - lo < 0.5) { const mid = (hi + lo) / 2; lo = mid - 0.25; hi = mid + 0.25; }  // >= 0.5 m span
    const top = 18;
    const bottom = h - 6;
    const left = 36;
    const right = w - 6;
    const tEnd = this.samples.at(-1)[0];
    const x = (t) => right - ((tEnd - t) / this.windowS) * (right - left);
    const y = (v) => bottom - ((v - lo) / (hi - lo)) * (bottom - top);
    ctx.fillText(`${hi.toFixed(1)} ${this.unit}`, 2, top + 4);
    ctx.fillText(`${lo.toFixed(1)} ${this.unit}`, 2, bottom);
    ctx.strokeStyle = '#5fc8e8';
    ctx.lineWidth = 1.5;
    ctx.beginPath();
    this.samples.forEach(([t, v], i) => (i ? ctx.lineTo(x(t), y(v)) : ctx.moveTo(x(t), y(v))));
    ctx.stroke();
  }
}
