// Orbit camera state and its pointer, wheel and touch controls. Angles in degrees, distances in
// metres, world z up; `target` null means "orbit the ROV" (the server uses its current position).

export class OrbitControls {
  constructor(element, onChange) {
    this.yaw = 200;       // direction from the target to the eye, about world z
    this.pitch = 25;      // eye elevation above the target
    this.distance = 3;    // eye to target
    this.fov = 60;        // vertical field of view
    this.target = null;   // [x, y, z] or null
    this.rovPosition = null;  // latest ROV position from the scene, for panning away from it
    this.onChange = onChange;
    this.pointers = new Map();
    this.#listen(element);
  }

  #changed() { this.onChange(); }

  orbit(dxPx, dyPx) {
    this.orbitBy(-dxPx * 0.3, dyPx * 0.3);
  }

  // Turns the eye about the target by degrees (keys: 5 degrees a press). Pitch stays in
  // [-30, 89]: below -30 the eye is under the seabed, at 90 the yaw is undefined.
  orbitBy(dYawDeg, dPitchDeg) {
    this.yaw = (((this.yaw + dYawDeg) % 360) + 360) % 360;
    this.pitch = Math.min(89, Math.max(-30, this.pitch + dPitchDeg));
    this.#changed();
  }

  // Sets any of yaw, pitch (deg), distance (m) and target ([x, y, z] m or null = follow the ROV).
  set({ yaw, pitch, distance, target } = {}) {
    if (yaw !== undefined) this.yaw = ((yaw % 360) + 360) % 360;
    if (pitch !== undefined) this.pitch = Math.min(89, Math.max(-30, pitch));
    if (distance !== undefined) this.distance = Math.min(200, Math.max(0.3, distance));
    if (target !== undefined) this.target = target === null ? null : [...target];
    this.#changed();
  }

  get following() { return this.target === null; }

  zoom(factor) {
    this.distance = Math.min(200, Math.max(0.3, this.distance * factor));
    this.#changed();
  }

  // Moves the target in the horizontal plane, in screen directions (right, up).
  pan(dxPx, dyPx, viewHeightPx) {
    const base = this.target ?? this.rovPosition;
    if (!base) return;
    // Metres per pixel at the target's distance.
    const m = (2 * this.distance * Math.tan((this.fov * Math.PI) / 360)) / viewHeightPx;
    const yaw = (this.yaw * Math.PI) / 180;
    // Camera right (horizontal) and forward-in-plane vectors for this yaw.
    const right = [-Math.sin(yaw), Math.cos(yaw)];
    const forward = [-Math.cos(yaw), -Math.sin(yaw)];
    this.target = [
      base[0] - (dxPx * right[0] - dyPx * forward[0]) * m,
      base[1] - (dxPx * right[1] - dyPx * forward[1]) * m,
      base[2],
    ];
    this.#changed();
  }

  recentre() {
    this.target = null;
    this.#changed();
  }

  #listen(el) {
    el.addEventListener('contextmenu', (e) => e.preventDefault());
    el.addEventListener('pointerdown', (e) => {
      el.setPointerCapture(e.pointerId);
      this.pointers.set(e.pointerId, { x: e.clientX, y: e.clientY, button: e.button, shift: e.shiftKey });
    });
    const end = (e) => {
      this.pointers.delete(e.pointerId);
      this.pinch = null;
    };
    el.addEventListener('pointerup', end);
    el.addEventListener('pointercancel', end);
    el.addEventListener('pointermove', (e) => {
      const p = this.pointers.get(e.pointerId);
      if (!p) return;
      const dx = e.clientX - p.x;
      const dy = e.clientY - p.y;
      p.x = e.clientX;
      p.y = e.clientY;
      if (this.pointers.size === 2) {
        this.#twoFinger(el);
      } else if (p.button === 2 || p.shift) {
        this.pan(dx, dy, el.clientHeight);
      } else {
        this.orbit(dx, dy);
      }
    });
    el.addEventListener('wheel', (e) => {
      e.preventDefault();
      this.zoom(Math.exp(e.deltaY * 0.001));
    }, { passive: false });
    el.addEventListener('dblclick', () => this.recentre());
  }

  // Two fingers: the change of their distance zooms, the motion of their midpoint pans.
  #twoFinger(el) {
    const [a, b] = [...this.pointers.values()];
    const mid = { x: (a.x + b.x) / 2, y: (a.y + b.y) / 2 };
    const spread = Math.hypot(a.x - b.x, a.y - b.y);
    if (this.pinch) {
      if (spread > 0 && this.pinch.spread > 0) this.zoom(this.pinch.spread / spread);
      this.pan(mid.x - this.pinch.mid.x, mid.y - this.pinch.mid.y, el.clientHeight);
    }
    this.pinch = { mid, spread };
  }
}
