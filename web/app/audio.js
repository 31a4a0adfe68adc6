// Sound in and out: the microphone through the resampling worklet, and a recording's playback
// delayed so that its sound meets the gestures made for it.

export class MicrophoneError extends Error {}

/**
 * Starts the microphone; `onChunk(int16Buffer, capturedAtMs)` gets 100 ms of 16 kHz PCM at a
 * time, `capturedAtMs` the performance.now() at which its first sample was heard. Returns
 * `{stop()}`; throws MicrophoneError when it is refused or missing.
 */
export async function startMicrophone(onChunk) {
  if (!navigator.mediaDevices?.getUserMedia) throw new MicrophoneError('this browser gives no microphone here (the page must come over http://localhost or https)');
  let media;
  try {
    media = await navigator.mediaDevices.getUserMedia({ audio: { channelCount: 1, echoCancellation: false, noiseSuppression: false, autoGainControl: false } });
  } catch (e) {
    const why = e.name === 'NotAllowedError' ? 'the microphone was refused: allow it in the address bar and try again'
      : e.name === 'NotFoundError' ? 'no microphone was found' : `the microphone failed: ${e.message}`;
    throw new MicrophoneError(why);
  }
  const context = new AudioContext();
  await context.audioWorklet.addModule('/app/pcm-worklet.js');
  const source = context.createMediaStreamSource(media);
  const node = new AudioWorkletNode(context, 'pcm-resampler', { numberOfInputs: 1, numberOfOutputs: 0 });
  // The audio clock's times to the page's clock (performance.now), for the latency.
  const toPageMs = (contextSeconds) => {
    const { contextTime, performanceTime } = context.getOutputTimestamp();
    return contextTime ? performanceTime + (contextSeconds - contextTime) * 1000 : performance.now() - 100;
  };
  node.port.onmessage = ({ data }) => onChunk(data.pcm, toPageMs(data.startedAt));
  source.connect(node);
  return {
    stop() {
      node.port.onmessage = null;
      source.disconnect();
      media.getTracks().forEach((t) => t.stop());
      context.close();
    },
  };
}

/** Plays a recording's bytes `delaySeconds` from now. `position()` is the audio second heard now
 * (negative before it starts), by the wall clock from the call, so that the gestures keep time
 * even where the browser keeps the sound muted. */
export async function playDelayed(bytes, delaySeconds) {
  const context = new AudioContext();
  let buffer;
  try {
    buffer = await context.decodeAudioData(bytes.slice(0));
  } catch (e) {
    context.close();
    throw new Error(`the browser cannot play this WAV: ${e.message ?? e}`);
  }
  const source = context.createBufferSource();
  source.buffer = buffer;
  source.connect(context.destination);
  const startedAt = performance.now();
  source.start(context.currentTime + delaySeconds);
  return {
    duration: buffer.duration,
    position: () => (performance.now() - startedAt) / 1000 - delaySeconds,
    stop() {
      try {
        source.stop();
      } catch {
        // not started yet
      }
      context.close();
    },
  };
}
