// The instruments over the picture (issue 23): heading, depth, altitude, pitch and roll, the dive
// clock and the recording state, and the alarms a pilot must not miss (clearance, a camera image
// that is blown out or black). Formatting only, from a scene message (proto/README.md "scene");
// plain ES module without the DOM, so that Node tests it. Anything missing reads "–".
import { NONE } from './hud.js';

const finite = (v) => typeof v === 'number' && Number.isFinite(v);

// "HDG 080°", with "(map)" when the world's heading is not the compass's.
export function headingText(pose) {
  if (!pose || !finite(pose.compass_deg)) return `HDG ${NONE}`;
  const deg = String(Math.round(((pose.compass_deg % 360) + 360) % 360) % 360).padStart(3, '0');
  return `HDG ${deg}°${pose.heading_reference === 'north' ? '' : ' (map)'}`;
}

// The dive clock, m:ss or h:mm:ss.
export function clockText(seconds) {
  if (!finite(seconds) || seconds < 0) return NONE;
  const s = Math.floor(seconds);
  const h = Math.floor(s / 3600), m = Math.floor((s % 3600) / 60), ss = String(s % 60).padStart(2, '0');
  return h > 0 ? `${h}:${String(m).padStart(2, '0')}:${ss}` : `${m}:${ss}`;
}

const signed = (v) => (finite(v) ? `${v >= 0 ? '+' : '−'}${Math.abs(v).toFixed(0)}°` : NONE);

// The instrument fields, each { label, text } (units on every number). `cockpitDepth`: Cockpit's
// data lake's depth, used when the scene has none.
export function instrumentFields(scene, cockpitDepth) {
  const pose = scene?.rov_pose;
  const depth = finite(scene?.depth_m) ? scene.depth_m : finite(cockpitDepth) ? cockpitDepth : null;
  const rec = scene?.recording;
  const pb = scene?.playback;
  return [
    { id: 'heading', text: headingText(pose) },
    { id: 'depth', text: `DEPTH ${depth === null ? NONE : `${depth.toFixed(1)} m`}` },
    { id: 'altitude', text: `ALT ${finite(scene?.altitude_m) ? `${scene.altitude_m.toFixed(2)} m` : NONE}` },
    { id: 'attitude', text: `PITCH ${signed(pose?.pitch_deg)} ROLL ${signed(pose?.roll_deg)}` },
    { id: 'clock', text: `DIVE ${clockText(scene?.dive_s)}` },
    { id: 'rec', text: rec ? (rec.state === 'writing' ? `REC ${clockText(rec.elapsed_s ?? 0)}` : 'REC STOPPED') : '' },
    // A replay: for everyone, whether it plays (and how fast) or is paused by a pilot or trainer.
    { id: 'playback', text: !pb ? '' : !pb.playing ? 'PAUSED' : pb.speed !== 1 ? `REPLAY ${pb.speed}×` : 'REPLAY' },
  ];
}

// The clearance threshold in force: this page's own (?clearance=M) when it warns earlier than the
// server, else the server's.
export function clearanceOf(scene, pageClearanceM) {
  const server = finite(scene?.alarm?.clearance_m) ? scene.alarm.clearance_m : null;
  if (finite(pageClearanceM) && (server === null || pageClearanceM > server)) return pageClearanceM;
  return server;
}

// The alarms to show now, most urgent first: [] when none. The clearance alarm needs an altitude
// in metres: the server's own alarm says so (it never fires on SLAM units), and this page's
// earlier threshold applies only when the scene's world is metric.
export function alarms(scene, pageClearanceM) {
  const out = [];
  const alarm = scene?.alarm;
  const altitude = scene?.altitude_m;
  const threshold = clearanceOf(scene, pageClearanceM);
  const metric = !scene?.scale || scene.scale.source !== 'none';
  const ownEarlier = finite(pageClearanceM) && threshold === pageClearanceM;
  const low = alarm?.clearance === true || (ownEarlier && metric && finite(altitude) && altitude < threshold);
  if (low) out.push({ id: 'clearance', text: `CLEARANCE ${finite(altitude) ? altitude.toFixed(2) : NONE} m (below ${threshold?.toFixed(2) ?? NONE} m)` });
  if (alarm?.camera === 'blown_out') out.push({ id: 'camera', text: 'CAMERA BLOWN OUT: the picture is white' });
  if (alarm?.camera === 'black') out.push({ id: 'camera', text: 'CAMERA BLACK: no picture' });
  return out;
}
