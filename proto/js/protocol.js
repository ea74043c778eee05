// The EgoExo wire protocol for JavaScript (browser and Node): the binary frame header and
// builders for client messages. proto/README.md is the reference; the C++ twin is
// proto/include/egoexo/proto/{frame_header,messages}.h. Keep the three in step.

export const FRAME_MAGIC = 0x46584745; // "EGXF" little-endian
export const FRAME_VERSION = 2;
export const FRAME_HEADER_BYTES = 132;
export const FRAME_FLAG_CAMERA = 1;  // flags bit 0: header.camera is valid
export const FRAME_FLAG_VEHICLE_HIDDEN = 2;  // bit 1: a trailing frame without the vehicle (too close)
export const FRAME_FLAG_REDUCED = 4;  // bit 2: fewer pixels than asked (a moving view, a busy server)
export const MODES = ['ego', 'eob', 'orbit', 'follow'];

// Byte offsets of the little-endian header fields.
export const OFFSETS = Object.freeze({
  magic: 0, version: 4, headerBytes: 6, seq: 8, mode: 12, quality: 13, flags: 14,
  frameNumber: 16, sceneVersion: 24, captureTimeNs: 32, viewReceivedNs: 40, sentNs: 48,
  renderMs: 56, encodeMs: 60, width: 64, height: 66, jpegBytes: 68,
  cameraPosition: 72, cameraOrientation: 84, intrinsics: 100, rovPosition: 116, altitude: 128,
});

// Parses one binary message (ArrayBuffer, or a Node Buffer/Uint8Array).
// Returns {header, jpeg} where jpeg is a Uint8Array view, or throws Error naming the problem.
export function parseFrame(data) {
  const bytes = data instanceof ArrayBuffer ? new Uint8Array(data)
      : new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
  if (bytes.byteLength < FRAME_HEADER_BYTES) {
    throw new Error(`frame of ${bytes.byteLength} bytes is shorter than its header`);
  }
  const v = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const le = true;
  if (v.getUint32(OFFSETS.magic, le) !== FRAME_MAGIC) throw new Error('bad frame magic');
  const version = v.getUint16(OFFSETS.version, le);
  if (version !== FRAME_VERSION) throw new Error(`frame version ${version}, expected ${FRAME_VERSION}`);
  if (v.getUint16(OFFSETS.headerBytes, le) !== FRAME_HEADER_BYTES) throw new Error('header size field disagrees with the version');
  const f32s = (o, n) => Array.from({ length: n }, (_, i) => v.getFloat32(o + 4 * i, le));
  const flags = v.getUint16(OFFSETS.flags, le);
  const u64 = (o) => Number(v.getBigUint64(o, le));  // ns since 1970 fit a double to ~0.25 us
  const header = {
    seq: v.getUint32(OFFSETS.seq, le),
    mode: MODES[v.getUint8(OFFSETS.mode)],
    quality: v.getUint8(OFFSETS.quality),
    frameNumber: u64(OFFSETS.frameNumber),
    sceneVersion: u64(OFFSETS.sceneVersion),
    captureTimeNs: u64(OFFSETS.captureTimeNs),
    viewReceivedNs: u64(OFFSETS.viewReceivedNs),
    sentNs: u64(OFFSETS.sentNs),
    renderMs: v.getFloat32(OFFSETS.renderMs, le),
    encodeMs: v.getFloat32(OFFSETS.encodeMs, le),
    width: v.getUint16(OFFSETS.width, le),
    height: v.getUint16(OFFSETS.height, le),
    jpegBytes: v.getUint32(OFFSETS.jpegBytes, le),
    flags,
    // The camera that drew the frame (orbit frames): pose in the world (OpenCV axes: x right,
    // y down, z forward; world z up, metres), intrinsics in this image's pixels, the ROV's
    // position and the camera's altitude (NaN: unknown); null when the frame has none.
    camera: (flags & FRAME_FLAG_CAMERA) === 0 ? null : {
      p_world_cam: f32s(OFFSETS.cameraPosition, 3),
      q_world_cam_xyzw: f32s(OFFSETS.cameraOrientation, 4),
      intrinsics: f32s(OFFSETS.intrinsics, 4),  // fx, fy, cx, cy
      p_world_rov: f32s(OFFSETS.rovPosition, 3),
      altitude_m: v.getFloat32(OFFSETS.altitude, le),
    },
  };
  if (bytes.byteLength - FRAME_HEADER_BYTES !== header.jpegBytes) {
    throw new Error(`jpeg_bytes ${header.jpegBytes} but ${bytes.byteLength - FRAME_HEADER_BYTES} follow`);
  }
  return { header, jpeg: bytes.subarray(FRAME_HEADER_BYTES) };
}

// Client messages. Angles in degrees, distances in metres, sizes in pixels.
// `token`: needed by the pilot and trainer roles (printed by the server at start).
export function hello(role = 'observer', name = '', token = undefined) {
  return JSON.stringify({ type: 'hello', role, name, ...(token ? { token } : {}) });
}

export function playback(action, fields = {}) {
  return JSON.stringify({ type: 'playback', action, ...fields });
}

// `view` fields: seq, mode, yaw, pitch, distance, target ([x,y,z] or null = the ROV), fov
// (vertical), width, height, quality, max_fps, rov (draw the vehicle, default true). Unset fields take the server's defaults.
export function view(fields) {
  return JSON.stringify({ type: 'view', mode: 'orbit', ...fields });
}

// The vehicle's sensors as the page read them (pilot only; the server needs --telemetry page):
// depth_m, roll_deg/pitch_deg/yaw_deg (ArduSub's NED attitude, all three or none), altitude_m
// (null: the altimeter had no echo). Fields left undefined are not sent.
export function telemetry(fields) {
  const out = { type: 'telemetry' };
  for (const key of ['depth_m', 'roll_deg', 'pitch_deg', 'yaw_deg', 'altitude_m']) {
    if (fields[key] !== undefined) out[key] = fields[key];
  }
  return JSON.stringify(out);
}

// Pilot and trainer: start a new recording of the dive, or stop the one being written.
export function record(action) {
  return JSON.stringify({ type: 'record', action });
}

export function ping(t) {
  return JSON.stringify({ type: 'ping', t });
}

// Trainer: bring every observer to this page's current view; `lock`: they may only follow it
// until `release`.
export function pushView({ lock = false, release = false } = {}) {
  return JSON.stringify({ type: 'push_view', ...(lock ? { lock: true } : {}), ...(release ? { release: true } : {}) });
}
