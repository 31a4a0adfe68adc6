// The stream's timeline, drawn on a canvas: steps coloured by the modality that won, the words
// sent (and those a step matched), the latency of each message, and where playback and the
// final frames are. The view follows the newest 20 seconds.
const COLOURS = { audio: '#5b8cff', text: '#ffa94d', pose: '#4fd18b', random: '#9aa0b4' };
const WINDOW_SECONDS = 20;

export const modalityColour = (m) => COLOURS[(m ?? '').replace('_second', '')] ?? '#9aa0b4';

export class Timeline {
  constructor(canvas) {
    this.canvas = canvas;
    this.reset();
    new ResizeObserver(() => this.draw()).observe(canvas);
  }

  reset() {
    this.steps = [];
    this.words = [];
    this.latencies = [];
    this.stepSeconds = 32 / 60;
    this.playhead = 0;
    this.finalUntil = 0;
    /** A recording's length: the view then shows it whole when it is short. */
    this.duration = null;
    this.draw();
  }

  draw() {
    const c = this.canvas;
    const dpr = window.devicePixelRatio || 1;
    const w = c.clientWidth;
    const h = c.clientHeight;
    if (!w || !h) return;
    if (c.width !== Math.round(w * dpr)) c.width = Math.round(w * dpr);
    if (c.height !== Math.round(h * dpr)) c.height = Math.round(h * dpr);
    const g = c.getContext('2d');
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.clearRect(0, 0, w, h);
    const left = 70;
    const whole = this.duration !== null && this.duration <= 2 * WINDOW_SECONDS;
    const span = whole ? Math.max(5, this.duration) : WINDOW_SECONDS;
    const end = whole ? span : Math.max(WINDOW_SECONDS, this.finalUntil + 1, this.playhead + 1);
    const start = end - span;
    const x = (t) => left + ((t - start) / span) * (w - left - 10);
    const rows = { steps: [14, 30], words: [52, 22], latency: [84, h - 84 - 18] };
    g.font = '11px Inter, system-ui, sans-serif';
    g.fillStyle = '#8d96b3';
    g.fillText('steps', 10, rows.steps[0] + 19);
    g.fillText('words', 10, rows.words[0] + 15);
    g.fillText('latency', 10, rows.latency[0] + 12);
    // Seconds grid.
    g.strokeStyle = 'rgba(141,150,179,0.12)';
    g.beginPath();
    const tick = span > 30 ? 5 : span > 12 ? 2 : 1;
    for (let t = Math.ceil(start); t <= end; t += 1) {
      g.moveTo(x(t), 8);
      g.lineTo(x(t), h - 16);
      if (t % tick === 0) g.fillText(`${t}s`, x(t) - 6, h - 4);
    }
    g.stroke();
    // Steps.
    for (const s of this.steps) {
      const t0 = s.index * this.stepSeconds;
      if (t0 + this.stepSeconds < start) continue;
      g.fillStyle = modalityColour(s.modality);
      g.globalAlpha = s.modality?.endsWith('_second') ? 0.6 : 0.95;
      g.fillRect(x(t0) + 1, rows.steps[0], Math.max(1, x(t0 + this.stepSeconds) - x(t0) - 2), rows.steps[1]);
      g.globalAlpha = 1;
      if (s.wordsLate) {
        g.fillStyle = '#ffd166';
        g.fillRect(x(t0) + 1, rows.steps[0] + rows.steps[1] - 4, x(t0 + this.stepSeconds) - x(t0) - 2, 4);
      }
    }
    // Words.
    for (const word of this.words) {
      if (word.end < start) continue;
      g.fillStyle = word.matched ? 'rgba(255,169,77,0.35)' : 'rgba(141,150,179,0.18)';
      g.fillRect(x(word.start), rows.words[0], Math.max(2, x(word.end) - x(word.start) - 1), rows.words[1]);
      g.fillStyle = word.matched ? '#ffd9b0' : '#c3c9dd';
      g.fillText(word.text, x(word.start) + 2, rows.words[0] + 15, Math.max(8, x(word.end) - x(word.start) + 30));
    }
    // Latency, from 0 to at least 2 s (more when it is higher).
    const [ly, lh] = rows.latency;
    const top = Math.max(2, ...this.latencies.filter((p) => p.at >= start).map((p) => Math.ceil(p.seconds)));
    const yOf = (s) => ly + lh - Math.min(1, s / top) * lh;
    g.strokeStyle = 'rgba(94,224,192,0.25)';
    g.setLineDash([3, 4]);
    g.beginPath();
    g.moveTo(left, yOf(1));
    g.lineTo(w - 10, yOf(1));
    g.stroke();
    g.setLineDash([]);
    g.fillStyle = 'rgba(141,150,179,0.8)';
    g.fillText('1 s', left - 22, yOf(1) + 4);
    g.strokeStyle = '#5ee0c0';
    g.lineWidth = 2;
    g.beginPath();
    this.latencies.filter((p) => p.at >= start).forEach((p, i) => (i ? g.lineTo(x(p.at), yOf(p.seconds)) : g.moveTo(x(p.at), yOf(p.seconds))));
    g.stroke();
    g.lineWidth = 1;
    // Final frames and playhead.
    g.fillStyle = 'rgba(124,156,255,0.10)';
    g.fillRect(x(start), 8, x(this.finalUntil) - x(start), h - 24);
    g.strokeStyle = '#ffffff';
    g.beginPath();
    g.moveTo(x(this.playhead), 6);
    g.lineTo(x(this.playhead), h - 14);
    g.stroke();
  }
}
