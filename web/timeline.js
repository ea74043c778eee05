// The shared timeline of a replayed dive (issue 23): its clock, who last used it ("paused by
// trainer Ana"), a scrub bar and the recording's bookmarks, for everyone; pilot and trainer
// control it (play, pause, seek, speed, set, remove and jump to bookmarks), students only see
// it. Hidden on live dives. The pure helpers are tested in Node; Timeline binds them to the
// #playback panel of index.html.
import { clockText } from './instruments.js';

const VERBS = { play: 'played', pause: 'paused', seek: 'moved', speed: 'speed set', jump: 'jumped' };

// "▶ 0:12 / 1:35" (the dive clock of the recording, and its length).
export function timelineText(pb) {
  if (!pb) return 'live';
  return `${pb.playing ? '▶' : '❚❚'} ${clockText(pb.t_s)} / ${clockText(pb.duration_s)}`;
}

// "paused by trainer Ana" once someone used a control, else "".
export function byText(pb) {
  if (!pb?.by || !VERBS[pb.action]) return '';
  return `${VERBS[pb.action]} by ${pb.by}`;
}

// Each bookmark's place on the scrub bar (percent of its width) and its label with its time.
export function bookmarkMarks(bookmarks, durationS) {
  return (bookmarks ?? []).map((b) => ({
    id: b.id,
    leftPercent: durationS > 0 ? Math.min(100, Math.max(0, (100 * b.t_s) / durationS)) : 0,
    title: `${clockText(b.t_s)} ${b.label}${b.by ? ` (${b.by})` : ''}`,
  }));
}

export class Timeline {
  // `els`: the panel's elements (index.html ids); `send(action, fields)` sends a playback
  // message; `onError(text)` shows a problem.
  constructor(els, send, onError) {
    this.els = els;
    this.send = send;
    this.onError = onError;
    this.bookmarks = [];
    this.durationS = 0;
    this.scrubbing = false;  // the user drags the bar: the scene does not move it meanwhile
    this.controls = false;
    els.scrub.addEventListener('input', () => { this.scrubbing = true; this.showScrubTime(); });
    els.scrub.addEventListener('change', () => {
      this.scrubbing = false;
      if (this.controls) this.send('seek', { t: Number(els.scrub.value) });
    });
    els.add.addEventListener('click', () => {
      const label = els.label.value.trim();
      if (!label) return this.onError('a bookmark needs a label: type one first');
      this.send('bookmark', { label });
      els.label.value = '';
    });
    els.jump.addEventListener('click', () => this.withSelected((id) => this.send('jump', { id })));
    els.remove.addEventListener('click', () => this.withSelected((id) => this.send('unbookmark', { id })));
  }

  withSelected(act) {
    const id = Number(this.els.list.value);
    if (!Number.isInteger(id) || id < 1) return this.onError('choose a bookmark first');
    act(id);
  }

  showScrubTime() {
    this.els.time.textContent = `↦ ${clockText(Number(this.els.scrub.value))} / ${clockText(this.durationS)}`;
  }

  // Every scene message: `role` decides whether the controls show.
  update(scene, role) {
    const pb = scene?.playback;
    const { panel, scrub, by } = this.els;
    panel.hidden = !pb;
    if (!pb) return;
    this.controls = role === 'pilot' || role === 'trainer';
    panel.classList.toggle('controls', this.controls);
    scrub.disabled = !this.controls;
    if (scrub.max !== String(pb.duration_s)) scrub.max = String(pb.duration_s);
    if (Array.isArray(scene.bookmarks)) {
      this.setBookmarks(scene.bookmarks, pb.duration_s);
    } else if (pb.duration_s !== this.durationS) {
      this.durationS = pb.duration_s;
      this.drawMarks();
    }
    if (!this.scrubbing) {
      scrub.value = String(pb.t_s);
      this.els.time.textContent = timelineText(pb);
    }
    by.textContent = byText(pb);
  }

  setBookmarks(list, durationS) {
    this.bookmarks = list;
    this.durationS = durationS;
    const { list: select } = this.els;
    const chosen = select.value;
    select.replaceChildren(new Option(`bookmarks (${list.length})`, ''));
    for (const m of bookmarkMarks(list, durationS)) select.add(new Option(m.title, String(m.id)));
    if (list.some((b) => String(b.id) === chosen)) select.value = chosen;
    this.drawMarks();
  }

  // A mark per bookmark over the bar; a click jumps the class there (pilot and trainer).
  drawMarks() {
    const marks = bookmarkMarks(this.bookmarks, this.durationS).map((m) => {
      const b = document.createElement('button');
      b.className = 'mark';
      b.style.left = `${m.leftPercent}%`;
      b.title = m.title;
      b.dataset.id = String(m.id);
      b.setAttribute('aria-label', `bookmark ${m.title}`);
      b.addEventListener('click', () => {
        if (this.controls) this.send('jump', { id: m.id });
      });
      return b;
    });
    this.els.marks.replaceChildren(...marks);
  }
}
