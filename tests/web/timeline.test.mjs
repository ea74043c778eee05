// The replay's shared timeline (issue 23) in Node: web/timeline.js's formatting.
import test from 'node:test';
import assert from 'node:assert/strict';
import { timelineText, byText, bookmarkMarks } from '../../web/timeline.js';

test('the clock reads as the dive time and the recording\'s length; live has none', () => {
  assert.equal(timelineText({ playing: true, t_s: 72.9, duration_s: 95 }), '▶ 1:12 / 1:35');
  assert.equal(timelineText({ playing: false, t_s: 0, duration_s: 3725 }), '❚❚ 0:00 / 1:02:05');
  assert.equal(timelineText(undefined), 'live');
});

test('who last used the clock, for every student', () => {
  assert.equal(byText({ by: 'trainer Ana', action: 'pause' }), 'paused by trainer Ana');
  assert.equal(byText({ by: 'pilot Bo', action: 'jump' }), 'jumped by pilot Bo');
  assert.equal(byText({ by: 'pilot Bo', action: 'seek' }), 'moved by pilot Bo');
  assert.equal(byText({ playing: true }), '', 'nobody yet');
  assert.equal(byText({ by: 'x', action: 'bookmark' }), '', 'not a clock action');
});

test('bookmarks sit on the bar at their share of the dive, labelled with their time', () => {
  const marks = bookmarkMarks([{ id: 1, t_s: 0, label: 'start', by: '' }, { id: 4, t_s: 47.5, label: 'pipe', by: 'trainer Ana' },
    { id: 5, t_s: 200, label: 'past the end', by: '' }], 95);
  assert.deepEqual(marks.map((m) => m.leftPercent), [0, 50, 100]);
  assert.equal(marks[1].title, '0:47 pipe (trainer Ana)');
  assert.equal(marks[0].title, '0:00 start');
  assert.deepEqual(bookmarkMarks(undefined, 10), []);
  assert.equal(bookmarkMarks([{ id: 1, t_s: 3, label: 'a' }], 0)[0].leftPercent, 0, 'no length yet');
});
