// The page's link honesty (issue 23) in Node: web/link_status.js is a plain ES module.
import test from 'node:test';
import assert from 'node:assert/strict';
import { ServerClock, FrameRate, LinkStatus, WELCOME_WAIT_MS } from '../../web/link_status.js';

test('the server clock comes from the pong with the smallest round trip; a frame\'s age follows', () => {
  const clock = new ServerClock(1_000_000);  // our performance.now() 0 is Unix 1,000,000 ms
  assert.equal(clock.synced, false);
  // The server runs 500 ms ahead. Ping at 100, pong stamped at the midpoint, back at 120.
  clock.addPong(100, (1_000_000 + 110 + 500) * 1e6, 120);
  assert.equal(clock.offsetMs, 500);
  // A slow pong (400 ms round trip, stamped late) does not move it.
  clock.addPong(200, (1_000_000 + 550 + 500) * 1e6, 600);
  assert.equal(clock.offsetMs, 500);
  // A frame captured at server Unix 1,000,700 ms, seen at our 300: 100 ms old.
  assert.equal(clock.ageMs((1_000_000 + 700) * 1e6, 300), 100);
  assert.equal(clock.ageMs(undefined, 300), null);
  // Garbage pongs are ignored.
  clock.addPong(700, NaN, 710);
  clock.addPong(800, 1e15, 790);
  assert.equal(clock.samples.length, 2);
});

test('the frame rate falls to 0 when frames stop, without waiting for another frame', () => {
  const rate = new FrameRate();
  for (let t = 10; t < 1000; t += 33.3) rate.add(t);
  assert.equal(rate.fps(1000), 30);
  assert.equal(rate.fps(1500), 15);
  assert.equal(rate.fps(2001), 0);
});

test('the link says refused, no session, closed and lost in a banner until a welcome resolves it', () => {
  const s = new LinkStatus();
  s.connecting(0);
  s.opened(10);
  assert.equal(s.banner(100), null);  // the welcome is on its way
  assert.equal(s.text(100), 'connecting…');
  assert.match(s.banner(10 + WELCOME_WAIT_MS + 1), /has not accepted this page/);
  assert.equal(s.text(10 + WELCOME_WAIT_MS + 1), 'no session');
  s.welcomed(20);
  assert.equal(s.ok, true);
  assert.equal(s.text(30), 'connected');
  assert.equal(s.banner(30), null);
  // The server went away: lost, with the countdown.
  s.lost('', 2030, 30);
  assert.equal(s.ok, false);
  assert.match(s.banner(40), /^Connection lost — retrying in 2 s\. The picture is not live\.$/);
  assert.equal(s.text(40), 'lost; retrying in 2 s');
  // Back, but the hello's token is refused: that stands through reconnects until a welcome.
  s.connecting(2100);
  s.opened(2110);
  s.refused("role 'pilot' needs its token", 2120);
  assert.equal(s.text(2200), 'refused');
  assert.match(s.banner(2200), /^Refused by the server: role 'pilot' needs its token\. .*ask for the current URL/);
  s.lost('', 5000, 3000);
  s.connecting(5000);
  s.opened(5010);
  assert.equal(s.state, 'refused');
  s.welcomed(6000);
  assert.equal(s.banner(6000), null);
  // Closed by the server with a reason.
  s.lost('observer slots are full', 9000, 8000);
  assert.equal(s.state, 'closed');
  assert.match(s.banner(8000), /closed this page's connection: observer slots are full\. Retrying in 1 s/);
});
