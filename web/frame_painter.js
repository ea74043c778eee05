// Draws decoded JPEG frames into a canvas, latest wins: frames that arrive while one is being
// decoded replace each other, so a slow browser shows the newest picture, never a backlog.
// Shared by the main view and the picture-in-picture inset. Updates `stats` (the test hooks):
// framesDrawn, drawnSeq, drawnMode (the mode the server rendered it in) and drawnWelcome (which
// session's frame: stats.welcomes when it was drawn).
// `onDrawn(frame)`, when given, runs after each frame is drawn (the orbit cues).
export class FramePainter {
  constructor(canvas, stats, onError, onDrawn = null) {
    this.canvas = canvas;
    this.ctx = canvas.getContext('2d');
    this.stats = stats;
    this.onError = onError;
    this.onDrawn = onDrawn;
    this.pending = null;
    this.drawing = false;
  }

  show(frame) {
    this.pending = frame;
    this.#drawNext();
  }

  async #drawNext() {
    if (this.drawing || !this.pending) return;
    this.drawing = true;
    const frame = this.pending;
    this.pending = null;
    try {
      const bitmap = await createImageBitmap(new Blob([frame.jpeg], { type: 'image/jpeg' }));
      if (this.canvas.width !== bitmap.width || this.canvas.height !== bitmap.height) {
        this.canvas.width = bitmap.width;
        this.canvas.height = bitmap.height;
      }
      this.ctx.drawImage(bitmap, 0, 0);
      bitmap.close();
      this.stats.framesDrawn++;
      this.stats.drawnSeq = frame.header.seq;
      this.stats.drawnMode = frame.header.mode;
      this.stats.drawnWelcome = this.stats.welcomes;
      if (this.onDrawn) this.onDrawn(frame);
    } catch (e) {
      this.onError(`could not decode a frame: ${e.message}`);
    } finally {
      this.drawing = false;
      if (this.pending) this.#drawNext();
    }
  }
}
