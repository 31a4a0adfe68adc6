// RIFF WAVE files: PCM 8/16/24/32-bit integers or 32/64-bit floats, any channel count
// (WAVE_FORMAT_EXTENSIBLE too). Gives the sample rate, channels and the samples in the form a
// stream takes: the file's own bytes for 16-bit PCM, else 32-bit floats.

export class WavError extends Error {
  constructor(message) {
    super(message);
    this.name = 'WavError';
  }
}

/**
 * `{sampleRate, channels, frames, seconds, encoding, data}` where `encoding` is `PCM_S16LE` or
 * `PCM_F32LE` and `data` a Uint8Array of interleaved samples in it.
 */
export function parseWav(input) {
  const bytes = input instanceof Uint8Array ? input : new Uint8Array(input);
  const view = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
  const tag = (at) => String.fromCharCode(...bytes.subarray(at, at + 4));
  if (bytes.length < 12 || tag(0) !== 'RIFF' || tag(8) !== 'WAVE') throw new WavError('not a WAV file (no RIFF/WAVE header)');
  let fmt = null;
  let data = null;
  for (let at = 12; at + 8 <= bytes.length;) {
    const id = tag(at);
    const size = view.getUint32(at + 4, true);
    const body = at + 8;
    if (id === 'fmt ') {
      if (size < 16) throw new WavError('a WAV fmt chunk shorter than 16 bytes');
      let format = view.getUint16(body, true);
      if (format === 0xfffe && size >= 40) format = view.getUint16(body + 24, true);
      fmt = { format, channels: view.getUint16(body + 2, true), sampleRate: view.getUint32(body + 4, true), bits: view.getUint16(body + 14, true) };
    } else if (id === 'data') {
      data = bytes.subarray(body, Math.min(body + size, bytes.length));
    }
    at = body + size + (size % 2);
  }
  if (!fmt) throw new WavError('a WAV file without a fmt chunk');
  if (!data) throw new WavError('a WAV file without a data chunk');
  const { format, channels, sampleRate, bits } = fmt;
  if (!channels || !sampleRate) throw new WavError(`a WAV file with ${channels} channels at ${sampleRate} Hz`);
  const width = bits / 8;
  const frames = Math.floor(data.length / (width * channels));
  const common = { sampleRate, channels, frames, seconds: frames / sampleRate };
  if (format === 1 && bits === 16) return { ...common, encoding: 'PCM_S16LE', data: data.slice(0, frames * channels * 2) };
  const n = frames * channels;
  const out = new Float32Array(n);
  const src = new DataView(data.buffer, data.byteOffset, data.byteLength);
  for (let i = 0; i < n; i += 1) {
    const at = i * width;
    if (format === 1 && bits === 8) out[i] = (src.getUint8(at) - 128) / 128;
    else if (format === 1 && bits === 24) out[i] = (((src.getUint8(at + 2) << 24) | (src.getUint8(at + 1) << 16) | (src.getUint8(at) << 8)) >> 8) / 8388608;
    else if (format === 1 && bits === 32) out[i] = src.getInt32(at, true) / 2147483648;
    else if (format === 3 && bits === 32) out[i] = src.getFloat32(at, true);
    else if (format === 3 && bits === 64) out[i] = src.getFloat64(at, true);
    else throw new WavError(`WAV format ${format} with ${bits}-bit samples: PCM 8/16/24/32-bit or float 32/64-bit only`);
  }
  return { ...common, encoding: 'PCM_F32LE', data: new Uint8Array(out.buffer) };
}
