// Feeding a parsed WAV (see wav.js) and its words into a stream: chunks of `chunkSeconds`, each
// word sent just before the first chunk that reaches its start (as a live recogniser would),
// paced at real time or as fast as the socket takes them.

const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

/** The config fields that describe a parsed WAV's samples. */
export function wavConfig(wav) {
  return { sampleRate: wav.sampleRate, channels: wav.channels, encoding: wav.encoding };
}

/**
 * Sends `wav`'s samples and `words`, then the end. `realtime` paces the chunks at the audio's
 * rate from the call; otherwise it only waits while more than `maxBuffered` bytes are queued.
 */
export async function feedWav(stream, wav, { words = [], realtime = false, chunkSeconds = 0.1, maxBuffered = 1 << 20, onChunk } = {}) {
  const bytesPerFrame = (wav.encoding === 'PCM_S16LE' ? 2 : 4) * wav.channels;
  const chunkFrames = Math.max(1, Math.round(wav.sampleRate * chunkSeconds));
  const started = Date.now();
  let next = 0;
  for (let frame = 0; frame < wav.frames; frame += chunkFrames) {
    const end = Math.min(wav.frames, frame + chunkFrames);
    const endSeconds = end / wav.sampleRate;
    while (next < words.length && words[next].start < endSeconds) stream.sendWord(words[next++]);
    if (realtime) {
      const due = started + (frame / wav.sampleRate) * 1000;
      if (due > Date.now()) await sleep(due - Date.now());
    } else {
      while (stream.bufferedAmount > maxBuffered) await sleep(5);
    }
    if (!stream.open) return;
    stream.sendAudio(wav.data.subarray(frame * bytesPerFrame, end * bytesPerFrame));
    onChunk?.(endSeconds);
  }
  while (next < words.length) stream.sendWord(words[next++]);
  stream.end();
}
