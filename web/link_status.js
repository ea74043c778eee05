// What the page tells a pilot about its link (issue 23: after a server restart a pilot page
// showed a frozen picture forever, reading "connected", with the fps frozen and a `view→frame`
// that only changed with the camera). Plain ES module without the DOM, so that Node tests it.
//
// - ServerClock: the server's wall clock as seen from here, from ping/pong (NTP's estimate: the
//   pong was stamped half a round trip after the ping left), keeping the sample with the
//   smallest round trip of the last 16, so that one slow pong does not move it.
// - FrameRate: frames over the last second, falling to 0 when they stop (not only when the next
//   one comes).
// - LinkStatus: the session's state and what a banner must say until it is resolved.
// Times are performance.now() milliseconds unless named otherwise.

export const STALE_AFTER_MS = 1000;  // a picture older than this is marked stale (a red edge)
export const WELCOME_WAIT_MS = 3000;  // connected this long without a welcome: say so

export class ServerClock {
  constructor(timeOriginMs = performance.timeOrigin) {
    this.timeOriginMs = timeOriginMs;  // Unix ms of performance.now() = 0
    this.samples = [];  // { rttMs, offsetMs }: server Unix ms minus ours
  }

  // A pong for a ping sent at `sentMs` (its echoed t), received at `nowMs`.
  addPong(sentMs, serverTimeNs, nowMs) {
    const rttMs = nowMs - sentMs;
    if (!(rttMs >= 0) || typeof serverTimeNs !== 'number' || !Number.isFinite(serverTimeNs)) return;
    const ourMidUnixMs = this.timeOriginMs + (sentMs + nowMs) / 2;
    this.samples.push({ rttMs, offsetMs: serverTimeNs / 1e6 - ourMidUnixMs });
    if (this.samples.length > 16) this.samples.shift();
  }

  get synced() { return this.samples.length > 0; }

  // Server Unix ms minus ours (0 until a pong came: the same machine's clock, say).
  get offsetMs() {
    if (!this.samples.length) return 0;
    return this.samples.reduce((a, b) => (b.rttMs < a.rttMs ? b : a)).offsetMs;
  }

  // The server's Unix time in ms at our `nowMs`.
  serverNowMs(nowMs) { return this.timeOriginMs + nowMs + this.offsetMs; }

  // How old a frame captured at `captureTimeNs` (server Unix ns) is at `nowMs`; null without one.
  ageMs(captureTimeNs, nowMs) {
    if (typeof captureTimeNs !== 'number' || !(captureTimeNs > 0)) return null;
    return this.serverNowMs(nowMs) - captureTimeNs / 1e6;
  }
}

export class FrameRate {
  constructor() { this.times = []; }
  add(nowMs) { this.times.push(nowMs); }
  // Frames within the last second before `nowMs`.
  fps(nowMs) {
    while (this.times.length && this.times[0] <= nowMs - 1000) this.times.shift();
    return this.times.length;
  }
}

// The session as the page knows it. States: 'connecting' (socket opening), 'waiting' (open,
// hello sent, no welcome yet), 'welcomed', 'refused' (the server answered the hello with
// `forbidden`: a wrong token, or one from an earlier run), 'closed' (the server closed the socket
// with a reason: full, origin, slots), 'lost' (no socket; retrying).
export class LinkStatus {
  constructor() {
    this.state = 'connecting';
    this.since = 0;       // performance.now() of the last change
    this.reason = '';     // the server's words for 'refused' and 'closed'
    this.retryAt = null;  // for 'lost' and 'closed': when the next try goes
  }

  #set(state, nowMs, reason = '') {
    this.state = state;
    this.since = nowMs;
    this.reason = reason;
  }

  connecting(nowMs) {
    // A refusal stands until a welcome: reconnecting with the same token will not cure it.
    if (this.state === 'refused') return;
    this.#set('connecting', nowMs);
  }
  opened(nowMs) { if (this.state !== 'refused') this.#set('waiting', nowMs); }
  welcomed(nowMs) { this.#set('welcomed', nowMs); }
  refused(message, nowMs) { this.#set('refused', nowMs, message); }
  // The socket closed: with the server's reason (a 1008 close), or none (the server went away).
  lost(closeReason, retryAt, nowMs) {
    this.retryAt = retryAt;
    if (this.state === 'refused') return;
    this.#set(closeReason ? 'closed' : 'lost', nowMs, closeReason || '');
  }

  // Whether the picture is live from this session.
  get ok() { return this.state === 'welcomed'; }

  // The HUD's link row.
  text(nowMs) {
    switch (this.state) {
      case 'welcomed': return 'connected';
      case 'waiting': return nowMs - this.since > WELCOME_WAIT_MS ? 'no session' : 'connecting…';
      case 'refused': return 'refused';
      case 'closed': return `closed; retrying in ${retryIn(this.retryAt, nowMs)} s`;
      case 'lost': return `lost; retrying in ${retryIn(this.retryAt, nowMs)} s`;
      default: return 'connecting…';
    }
  }

  // The banner (null: none). It stays until the state is resolved.
  banner(nowMs) {
    switch (this.state) {
      case 'refused':
        return `Refused by the server: ${this.reason || 'forbidden'}. This page's link is wrong or from an ` +
          'earlier run of the server: ask for the current URL. The picture is not live.';
      case 'closed':
        return `The server closed this page's connection: ${this.reason}. Retrying in ${retryIn(this.retryAt, nowMs)} s; ` +
          'the picture is not live.';
      case 'lost': {
        const s = retryIn(this.retryAt, nowMs);
        return s > 0 ? `Connection lost — retrying in ${s} s. The picture is not live.`
          : 'Connection lost — retrying now. The picture is not live.';
      }
      case 'waiting':
        return nowMs - this.since > WELCOME_WAIT_MS
          ? 'Connected, but the server has not accepted this page (no welcome): the picture is not live.'
          : null;
      default:
        return null;
    }
  }
}

function retryIn(retryAt, nowMs) {
  return retryAt === null ? 0 : Math.max(0, Math.ceil((retryAt - nowMs) / 1000));
}
