// Orbit cues over the picture (issue 23: from afar the ground was "a carpet in a void, with no
// grid or scale", and its holes read as a rendering bug): a seabed grid with its spacing, range
// rings around the ROV, a drop line from the ROV to the ground with the altitude on it, and a
// legend that says what the dark gaps in the ground are. Drawn in the frame's own pixels from
// the camera the server drew it with (the frame header's camera, proto/README.md "Binary
// frames"), so they stay registered with the picture whatever the orbit does. The ground is
// taken as the plane z = ROV z - altitude (world z up, metres): the fused 2.5D ground is near
// level under the vehicle. Pure geometry plus one draw function; Node tests the geometry.

const NEAR_M = 0.05;  // points closer to the camera plane than this are clipped

// Camera -> world rotation (row-major 3x3) from a unit quaternion [x, y, z, w].
export function rotationFromQuaternion([x, y, z, w]) {
  return [
    [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
    [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
    [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
  ];
}

// The rotation of a header's camera, computed once per camera (toCamera runs for every point
// of every cue of every frame).
const rotations = new WeakMap();
function rotationOf(camera) {
  let R = rotations.get(camera);
  if (!R) rotations.set(camera, (R = rotationFromQuaternion(camera.q_world_cam_xyzw)));
  return R;
}

// p_cam = R_world_cam^T (p_world - p_world_cam): a world point in the camera's axes (OpenCV:
// x right, y down, z forward).
export function toCamera(camera, p) {
  const R = rotationOf(camera);
  const d = [0, 1, 2].map((i) => p[i] - camera.p_world_cam[i]);
  return [0, 1, 2].map((j) => R[0][j] * d[0] + R[1][j] * d[1] + R[2][j] * d[2]);
}

// Pixel [u, v] of a point in camera axes (in front of the camera).
export function pixelOf(camera, c) {
  const [fx, fy, cx, cy] = camera.intrinsics;
  return [(fx * c[0]) / c[2] + cx, (fy * c[1]) / c[2] + cy];
}

// The part of the world segment a-b in front of the camera, in pixels, or null.
export function projectSegment(camera, a, b) {
  let ca = toCamera(camera, a), cb = toCamera(camera, b);
  if (ca[2] < NEAR_M && cb[2] < NEAR_M) return null;
  if (ca[2] < NEAR_M || cb[2] < NEAR_M) {
    const t = (NEAR_M - ca[2]) / (cb[2] - ca[2]);
    const cut = [0, 1, 2].map((i) => ca[i] + t * (cb[i] - ca[i]));
    if (ca[2] < NEAR_M) ca = cut; else cb = cut;
  }
  return [pixelOf(camera, ca), pixelOf(camera, cb)];
}

// A grid spacing that gives about a dozen cells across the view at this distance: 0.5, 1, 2,
// 5, 10, 20 ... m.
export function gridSpacing(distanceM) {
  const target = Math.max(0.5, distanceM / 4);
  for (const s of [0.5, 1, 2, 5, 10, 20, 50, 100, 200, 500]) if (s >= target) return s;
  return 1000;
}

// What to draw for one frame: segments in pixels, each with its kind ('grid', 'ring', 'drop'),
// and labels {u, v, text}. Null when the frame has no camera or the altitude is unknown.
export function cueGeometry(camera, { grid = true, rings = true } = {}) {
  if (!camera || !Number.isFinite(camera.altitude_m)) return null;
  const [rx, ry, rz] = camera.p_world_rov;
  const groundZ = rz - camera.altitude_m;
  const distance = Math.hypot(...[0, 1, 2].map((i) => camera.p_world_cam[i] - camera.p_world_rov[i]));
  const spacing = gridSpacing(distance);
  const segments = [], labels = [];
  const add = (kind, a, b) => {
    const s = projectSegment(camera, a, b);
    if (s) segments.push({ kind, from: s[0], to: s[1] });
  };
  if (grid) {
    // Lines on multiples of the spacing (world-fixed: they do not slide with the vehicle).
    const cells = 12;
    const x0 = Math.round(rx / spacing) * spacing, y0 = Math.round(ry / spacing) * spacing;
    const half = cells * spacing;
    for (let k = -cells; k <= cells; ++k) {
      add('grid', [x0 + k * spacing, y0 - half, groundZ], [x0 + k * spacing, y0 + half, groundZ]);
      add('grid', [x0 - half, y0 + k * spacing, groundZ], [x0 + half, y0 + k * spacing, groundZ]);
    }
  }
  const ringRadii = rings ? [spacing, 2 * spacing, 5 * spacing] : [];
  for (const r of ringRadii) {
    const n = 72;
    for (let i = 0; i < n; ++i) {
      const a0 = (2 * Math.PI * i) / n, a1 = (2 * Math.PI * (i + 1)) / n;
      add('ring', [rx + r * Math.cos(a0), ry + r * Math.sin(a0), groundZ], [rx + r * Math.cos(a1), ry + r * Math.sin(a1), groundZ]);
    }
    const at = toCamera(camera, [rx + r, ry, groundZ]);
    if (at[2] > NEAR_M) labels.push({ kind: 'ring', at: pixelOf(camera, at), text: `${r} m` });
  }
  // The drop line, with the altitude at its middle.
  add('drop', [rx, ry, rz], [rx, ry, groundZ]);
  const mid = toCamera(camera, [rx, ry, (rz + groundZ) / 2]);
  if (mid[2] > NEAR_M) labels.push({ kind: 'drop', at: pixelOf(camera, mid), text: `${camera.altitude_m.toFixed(2)} m` });
  return { segments, labels, spacing, ringRadii, groundZ };
}

// The legend line: what each cue is, and what the gaps in the ground are.
export function legendText(geometry, { grid = true, rings = true } = {}) {
  if (!geometry) return 'no altitude yet: no grid or drop line';
  const parts = [];
  if (grid) parts.push(`grid ${geometry.spacing} m`);
  if (rings) parts.push(`rings ${geometry.ringRadii.join(', ')} m`);
  parts.push('dark gaps in the ground: no data');
  return parts.join(' · ');
}

const STYLE = {
  grid: { color: 'rgba(200, 230, 240, 0.28)', width: 1 },
  ring: { color: 'rgba(255, 209, 102, 0.7)', width: 1.5 },
  drop: { color: 'rgba(255, 255, 255, 0.95)', width: 2 },
};

// Draws the cues of `camera` into `ctx` (a canvas of the frame's size), cleared first; `show`:
// {grid, rings} (the drop line always, when there is an altitude). Returns the geometry drawn
// (for the legend and the tests), or null.
export function drawCues(ctx, camera, show) {
  const { width, height } = ctx.canvas;
  ctx.clearRect(0, 0, width, height);
  if (!camera) return null;
  const g = cueGeometry(camera, show);
  const font = Math.max(11, Math.round(width / 70));
  ctx.font = `${font}px system-ui, sans-serif`;
  ctx.textBaseline = 'middle';
  if (g) {
    for (const kind of ['grid', 'ring', 'drop']) {
      ctx.strokeStyle = STYLE[kind].color;
      ctx.lineWidth = STYLE[kind].width * Math.max(1, width / 960);
      ctx.setLineDash(kind === 'drop' ? [6, 4] : []);
      ctx.beginPath();
      for (const s of g.segments.filter((x) => x.kind === kind)) {
        ctx.moveTo(s.from[0], s.from[1]);
        ctx.lineTo(s.to[0], s.to[1]);
      }
      ctx.stroke();
    }
    ctx.setLineDash([]);
    for (const l of g.labels) {
      ctx.fillStyle = 'rgba(4, 20, 28, 0.7)';
      const w = ctx.measureText(l.text).width;
      ctx.fillRect(l.at[0] + 4, l.at[1] - font * 0.7, w + 8, font * 1.4);
      ctx.fillStyle = l.kind === 'drop' ? '#fff' : '#ffd166';
      ctx.fillText(l.text, l.at[0] + 8, l.at[1]);
    }
  }
  return g;
}
