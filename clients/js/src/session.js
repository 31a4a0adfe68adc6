// What a stream has given so far: its header, steps, warnings, end and every final frame in
// order. Feed it each server message; it knows nothing of the socket.

export class Session {
  constructor() {
    this.header = null;
    this.steps = [];
    this.warnings = [];
    this.end = null;
    /** Final frames, frame index -> numbers (4 per joint for FRAME_FORMAT_QUATERNIONS). */
    this.frames = [];
  }

  /** Takes one server message; returns the index range [from, to) of frames it made final. */
  add(message) {
    switch (message.type) {
      case 'header':
        this.header = message;
        return [0, 0];
      case 'step':
        this.steps.push(message);
        return this.#addFrames(message.framesStart, message.frames);
      case 'warning':
        this.warnings.push(message);
        return [0, 0];
      case 'end':
        this.end = message;
        return this.#addFrames(message.framesStart, message.frames);
      default:
        return [0, 0];
    }
  }

  #addFrames(start, frames = []) {
    const from = Number(start ?? 0);
    frames.forEach((frame, i) => {
      this.frames[from + i] = frame;
    });
    return [from, from + frames.length];
  }

  /** The frames from 0 with none missing (a gap would mean a lost message). */
  contiguousFrames() {
    const out = [];
    for (let i = 0; i < this.frames.length; i += 1) {
      if (!this.frames[i]) throw new Error(`frame ${i} never came`);
      out.push(this.frames[i]);
    }
    return out;
  }
}
