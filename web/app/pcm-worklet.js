// AudioWorklet: the microphone's first channel resampled to 16 kHz (a windowed-sinc low-pass at
// 0.9 × 8 kHz, any input rate) and posted as 16-bit little-endian PCM, 100 ms a message, with
// the audio clock's time of its first sample.
const OUT_RATE = 16000;
const HALF_TAPS = 16;

class PcmResampler extends AudioWorkletProcessor {
  constructor() {
    super();
    this.step = sampleRate / OUT_RATE;
    this.cutoff = Math.min(1, OUT_RATE / sampleRate) * 0.9;
    this.history = new Float32Array(4096);
    this.filled = 0;
    this.position = HALF_TAPS;
    this.out = new Int16Array(OUT_RATE / 10);
    this.outFill = 0;
  }

  kernel(x) {
    if (Math.abs(x) >= HALF_TAPS) return 0;
    const window = 0.5 + 0.5 * Math.cos((Math.PI * x) / HALF_TAPS);
    const arg = Math.PI * this.cutoff * x;
    return this.cutoff * (x === 0 ? 1 : Math.sin(arg) / arg) * window;
  }

  process(inputs) {
    const input = inputs[0]?.[0];
    if (!input) return true;
    if (this.filled + input.length > this.history.length) {
      const keep = Math.floor(this.position) - HALF_TAPS;
      this.history.copyWithin(0, keep, this.filled);
      this.filled -= keep;
      this.position -= keep;
    }
    this.history.set(input, this.filled);
    this.filled += input.length;
    while (this.position + HALF_TAPS < this.filled) {
      const centre = Math.floor(this.position);
      const frac = this.position - centre;
      let sum = 0;
      for (let k = -HALF_TAPS + 1; k <= HALF_TAPS; k += 1) sum += this.history[centre + k] * this.kernel(k - frac);
      const s = Math.max(-1, Math.min(1, sum));
      this.out[this.outFill++] = s < 0 ? s * 32768 : s * 32767;
      if (this.outFill === this.out.length) {
        const chunk = this.out.slice();
        // The audio clock's time of the chunk's first sample, for the page's latency.
        const lastAt = currentTime + (this.position - this.filled + input.length) / sampleRate;
        const startedAt = lastAt - (chunk.length - 1) / OUT_RATE;
        this.port.postMessage({ pcm: chunk.buffer, startedAt }, [chunk.buffer]);
        this.outFill = 0;
      }
      this.position += this.step;
    }
    return true;
  }
}

registerProcessor('pcm-resampler', PcmResampler);
