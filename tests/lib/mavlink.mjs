// An independent MAVLink reader for the tests (shares no code with telemetry/src): CRC-16/MCRF4XX
// with each message's CRC_EXTRA, tlog records, and re-signing a frame after editing it.
import fs from 'node:fs';

// CRC_EXTRA of the messages egoexo decodes (MAVLink common.xml and ardupilotmega.xml).
export const CRC_EXTRA = { 0: 50, 2: 137, 29: 115, 30: 39, 33: 104, 74: 20, 132: 85, 137: 195, 143: 131, 173: 83, 178: 47 };

export function x25(bytes, crc = 0xffff) {
  for (const b of bytes) {
    let t = (b ^ (crc & 0xff)) & 0xff;
    t = (t ^ (t << 4)) & 0xff;
    crc = ((crc >> 8) ^ (t << 8) ^ (t << 3) ^ (t >> 4)) & 0xffff;
  }
  return crc;
}

// The frames of a tlog: [{t_us, frame: Buffer}].
export function tlogRecords(file) {
  const buf = fs.readFileSync(file);
  const out = [];
  for (let at = 0; at + 8 < buf.length;) {
    const v2 = buf[at + 8] === 0xfd;
    const len = buf[at + 9];
    const signed = v2 && (buf[at + 10] & 1);
    const n = (v2 ? 10 : 6) + len + 2 + (signed ? 13 : 0);
    out.push({ t_us: buf.readBigUInt64BE(at), frame: Buffer.from(buf.subarray(at + 8, at + 8 + n)) });
    at += 8 + n;
  }
  return out;
}

export function msgid(frame) {
  return frame[0] === 0xfd ? frame[7] | (frame[8] << 8) | (frame[9] << 16) : frame[5];
}

// A MAVLink 2 frame's CRC recomputed after its header or payload was edited.
export function resign(frame) {
  const len = frame[1];
  const crc = x25([CRC_EXTRA[msgid(frame)]], x25(frame.subarray(1, 10 + len)));
  frame[10 + len] = crc & 0xff;
  frame[11 + len] = crc >> 8;
  return frame;
}
