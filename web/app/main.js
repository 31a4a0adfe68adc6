// The page: a stream from the microphone or a recording, shown on a character as it comes.
import { GestureStream, Session, StreamError, fetchInfo, feedWav, parseTranscript, parseWav, wavConfig } from 'qpgesture-client';
import { createStage } from './scene.js';
import { Character } from './character.js';
import { Avatar } from './avatar.js';
import { MicrophoneError, playDelayed, startMicrophone } from './audio.js';
import { Timeline, modalityColour } from './timeline.js';
import { apiKey, keepApiKey, markApiKey, playbackMargin, settingsConfig, showDatabases } from './settings.js';
import { downloadBvh, downloadGlb } from './export.js';

const $ = (id) => document.getElementById(id);
const base = window.location.origin;
const MAX_RECONNECTS = 5;
const STEP_ROWS = 300;

const stage = createStage($('viewport'));
const timeline = new Timeline($('timeline'));

/** Everything the page knows; `window.qpgesture` shows it to tests. */
const state = {
  info: null,
  status: 'idle',
  character: null,
  avatar: null,
  session: new Session(),
  run: null,
  latencies: [],
  errors: [],
  file: null,
  reconnects: 0,
  framesShown: 0,
};

// ---- status and messages -------------------------------------------------------------------

function setStatus(status, text = status) {
  state.status = status;
  const pill = $('status');
  pill.className = `pill ${status}`;
  pill.textContent = text;
}

function banner(kind, text) {
  const b = $('banner');
  if (!text) {
    b.hidden = true;
    return;
  }
  b.className = `banner ${kind}`;
  b.textContent = text;
  b.hidden = false;
  if (kind === 'error' || kind === 'key') state.errors.push(text);
}

/** What the client needs for this server: the key of the settings, if any. */
const keyed = () => ({ apiKey: apiKey() });

/** A key the server wants or refused, or one that cannot be a key (the client's codes). */
const isKeyError = (e) => e instanceof StreamError && (e.code === 'unauthenticated' || e.code === 'bad_api_key');

/** What to tell about a key error, the key field marked; the text never holds the key. */
function keyText(e) {
  markApiKey(true);
  if (e.code === 'bad_api_key') return `The API key under Settings cannot be a key: ${e.message.replace(/^the API key /, 'it ')}.`;
  return apiKey() === null
    ? 'This server needs an API key (HTTP 401): enter it under Settings → API key.'
    : 'The server refused the API key (HTTP 401): it is wrong or no longer valid. Check it under Settings → API key.';
}

/** A connection that failed. Browsers report a refused upgrade (401 for a key, 429 for a full
 * server) only as a failure; the client asked /v1/info after it (`error.info`) to tell which. */
function connectFailure(error) {
  const info = error.info;
  if (!info) return `Cannot reach the server at ${base}: is qpgesture serve running?`;
  if (info.activeStreams >= info.limits.maxStreams) {
    return `The server is full (HTTP 429): ${info.activeStreams} of ${info.limits.maxStreams} streams are running. Try again in a moment.`;
  }
  if (!info.ready) return 'The server is starting or shutting down (not ready). Try again in a moment.';
  return `The server refused the stream: ${apiKey() === null ? '' : 'the API key\'s streams may all be open (HTTP 429), or '}this page's origin is not allowed (HTTP 403).`;
}

/** A failure to open a stream as a banner's kind and text, and whether trying again may help. */
function openFailure(e) {
  if (isKeyError(e)) return { kind: 'key', text: keyText(e), retry: false };
  if (e instanceof StreamError && e.code === 'connect_failed') return { kind: 'error', text: connectFailure(e), retry: true };
  return { kind: 'error', text: e instanceof StreamError ? streamErrorText(e) : e.message, retry: false };
}

// ---- characters ----------------------------------------------------------------------------

function showCharacter(header) {
  if (state.character) stage.scene.remove(state.character.root);
  state.character = new Character(header);
  state.character.idle();
  stage.scene.add(state.character.root);
  state.character.root.visible = !state.avatar;
}

async function loadAvatar(file) {
  try {
    const avatar = await Avatar.load(file.name, await file.arrayBuffer());
    const target = avatar.targetFor(state.info?.targets ?? []);
    if (state.avatar) {
      stage.scene.remove(state.avatar.root);
      state.avatar.dispose();
    }
    state.avatar = avatar;
    stage.scene.add(avatar.root);
    if (state.character) state.character.root.visible = false;
    $('avatar-name').textContent = `${file.name} (${avatar.vrm ? 'VRM' : 'glTF'}, target "${target}")`;
    $('avatar-reset').hidden = false;
    banner('info', state.run ? `${file.name} loaded: it moves from the next stream on.` : `${file.name} loaded: start the microphone or play a recording.`);
  } catch (e) {
    banner('error', `Cannot use ${file.name}: ${e.message}`);
  }
}

function useBuiltIn() {
  if (state.avatar) {
    stage.scene.remove(state.avatar.root);
    state.avatar.dispose();
    state.avatar = null;
  }
  if (state.character) state.character.root.visible = true;
  $('avatar-name').textContent = 'built-in character';
  $('avatar-reset').hidden = true;
}

/** Opens a stream only for its header, to show the database's skeleton before anyone speaks. */
async function previewSkeleton() {
  try {
    const stream = await GestureStream.open(base, { ...settingsConfig(), sampleRate: 16000, encoding: 'PCM_S16LE', withoutWords: true }, keyed());
    const header = await stream.next();
    // Leaving before any audio: the server drops the session (an end without audio is an error).
    stream.close();
    if (header?.type === 'header' && !state.run) showCharacter(header);
  } catch (e) {
    const failure = openFailure(e);
    banner(failure.kind, failure.kind === 'error' && !failure.retry ? `The skeleton could not be loaded: ${failure.text}` : failure.text);
  }
}

// ---- a stream ------------------------------------------------------------------------------

function resetSession() {
  state.session = new Session();
  state.latencies = [];
  state.framesShown = 0;
  timeline.reset();
  $('steps').replaceChildren();
  $('step-count').textContent = '0';
  $('winner').textContent = '—';
  $('latency').textContent = '—';
  $('summary').textContent = '';
  $('words-now').textContent = '';
  $('download-bvh').disabled = true;
  $('download-glb').disabled = true;
}

function onHeader(header) {
  const algorithmic = header.matchLookaheadSeconds + header.frameLookaheadSeconds;
  $('algo-latency').textContent = `${(algorithmic * 1000).toFixed(0)} ms`;
  showCharacter(header);
  if (state.avatar) {
    try {
      state.avatar.bind(header);
    } catch (e) {
      banner('error', e.message);
    }
  }
  timeline.stepSeconds = (header.codeFrames * header.stepCodes) / header.fps;
  return algorithmic;
}

function onStep(step, run) {
  const li = document.createElement('li');
  const compute = step.timings ? (Number(step.timings.matchUs) + Number(step.timings.textUs) + Number(step.timings.decodeUs)) / 1000 : null;
  const chip = document.createElement('span');
  chip.className = `chip ${(step.modality ?? '').replace('_second', '')}${step.modality?.endsWith('_second') ? ' second' : ''}`;
  chip.textContent = modalityLabel(step.modality);
  chip.title = step.modality;
  const winner = document.createElement('span');
  winner.append(chip);
  li.append(cell(String(step.index)), cell(step.codes.join(' '), 'codes'), winner, cell(compute === null ? '—' : `${compute.toFixed(1)} ms`, 'ms'));
  if (step.context || step.wordsLate) {
    const words = cell(`${step.context ? `“${step.context}”` : ''}${step.wordsLate ? ' · went ahead without all its words' : ''}`, `ctx${step.wordsLate ? ' late' : ''}`);
    words.title = step.context;
    li.append(words);
  }
  $('steps').prepend(li);
  while ($('steps').childElementCount > STEP_ROWS) $('steps').lastElementChild.remove();
  $('step-count').textContent = String(state.session.steps.length);
  $('winner').innerHTML = '';
  const w = document.createElement('span');
  w.className = 'chip';
  w.style.background = modalityColour(step.modality);
  w.textContent = modalityLabel(step.modality);
  $('winner').append(w);
  if (step.context) {
    $('words-now').textContent = `“${step.context}”`;
    for (const word of run.words) if (step.context.toLowerCase().includes(word.text.toLowerCase()) && Math.abs(word.start - Number(step.firstFrame) / run.fps) < 3) word.matched = true;
  }
  timeline.steps.push(step);
}

/** `audio_second` as "audio 2nd" (the second-best candidate of that modality won). */
const modalityLabel = (m = '') => m.replace('_second', ' 2nd');

function cell(text, cls) {
  const span = document.createElement('span');
  span.textContent = text;
  if (cls) span.className = cls;
  return span;
}

function onFrames([from, to], run) {
  if (to <= from) return;
  const now = performance.now();
  const heardAt = run.heardAt(from / run.fps);
  if (heardAt === null) return;
  const seconds = (now - heardAt) / 1000;
  state.latencies.push(seconds);
  timeline.latencies.push({ at: from / run.fps, seconds });
  timeline.finalUntil = to / run.fps;
  $('latency').textContent = `${(seconds * 1000).toFixed(0)} ms`;
  $('download-bvh').disabled = false;
  $('download-glb').disabled = false;
}

function onEnd(end) {
  const winners = Object.entries(end.winners ?? {}).map(([k, v]) => `${k} ${v}`).join(', ');
  const p50 = median(state.latencies);
  $('summary').textContent = `${end.steps} steps over ${Number(end.audioSeconds).toFixed(1)} s · step compute p50 ${(end.computeP50Us / 1000).toFixed(1)} ms, p99 ${(end.computeP99Us / 1000).toFixed(1)} ms · latency p50 ${p50 === null ? '—' : `${(p50 * 1000).toFixed(0)} ms`}`;
  $('download-info').textContent = `${state.session.frames.length} frames`;
  banner('info', `Stream ended: ${end.steps} steps (${winners || 'none'}), ${end.lateSteps} late, latency p50 ${p50 === null ? '—' : `${(p50 * 1000).toFixed(0)} ms`}.`);
}

const median = (xs) => (xs.length ? [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)] : null);

/** Reads a stream to its end; the run says when its audio was heard and what plays now. */
async function readStream(stream, run) {
  for await (const message of stream) {
    const frames = state.session.add(message);
    if (message.type === 'step') onStep(message, run);
    if (message.type === 'warning' && message.code !== 'words_late') banner('warn', `${message.code}: ${message.message}`);
    if (message.type === 'end') onEnd(message);
    onFrames(frames, run);
  }
}

function streamConfig(source) {
  const config = { ...settingsConfig(), ...source, frameFormat: 'FRAME_FORMAT_QUATERNIONS' };
  if (state.avatar) config.target = state.avatar.targetFor(state.info?.targets ?? []);
  return config;
}

async function openStream(source) {
  setStatus('connecting', 'connecting…');
  try {
    const stream = await GestureStream.open(base, streamConfig(source), keyed());
    const header = await stream.next();
    if (header?.type !== 'header') throw new StreamError('no_header', 'the server sent no header');
    return { stream, header };
  } catch (e) {
    if (!isKeyError(e) && !(e instanceof StreamError && e.code === 'connect_failed')) throw e;
    const failure = openFailure(e);
    throw Object.assign(new Error(failure.text), { retry: failure.retry, kind: failure.kind });
  }
}

/** The run of a recording: its audio sent in real time, its sound played delayed by the
 * algorithmic latency plus the margin, the character showing the frames of what is heard. */
async function playFile() {
  const { wav, bytes, words, name } = state.file;
  stopRun();
  resetSession();
  banner();
  let opened;
  try {
    opened = await openStream({ ...wavConfig(wav), withoutWords: words.length === 0 });
  } catch (e) {
    setStatus('error', e.kind === 'key' ? 'key needed' : 'error');
    banner(e.kind ?? 'error', streamErrorText(e));
    return;
  }
  const { stream, header } = opened;
  state.session.add(header);
  const algorithmic = onHeader(header);
  const delay = algorithmic + playbackMargin();
  const run = { kind: 'file', stream, fps: header.fps, words: words.map((w) => ({ ...w })), stopped: false };
  timeline.words = run.words;
  timeline.duration = wav.seconds;
  state.run = run;
  try {
    run.player = await playDelayed(bytes, delay);
  } catch (e) {
    banner('error', `${name}: ${e.message}`);
    stream.close();
    state.run = null;
    setStatus('error', 'error');
    return;
  }
  const sentAt = performance.now();
  run.heardAt = (seconds) => sentAt + seconds * 1000;
  run.position = () => run.player.position();
  setStatus('streaming', `playing ${name}`);
  banner('info', `Playing ${name}: sound ${(delay * 1000).toFixed(0)} ms behind the audio sent, to meet its gestures.`);
  setTimeout(() => run === state.run && $('banner').classList.contains('info') && banner(), 4000);
  const feeding = feedWav(stream, wav, { words, realtime: true }).catch((e) => banner('error', `Sending the audio failed: ${e.message}`));
  try {
    await readStream(stream, run);
    await feeding;
    setStatus('idle', 'done');
  } catch (e) {
    if (!run.stopped) {
      setStatus('error', 'error');
      banner('error', streamErrorText(e));
    }
  }
}

function streamErrorText(e) {
  if (!(e instanceof StreamError)) return e.message;
  if (e.closeCode === 1013) return `The server is full or shutting down (close 1013): ${e.message}`;
  return `${e.code}: ${e.message}`;
}

/** The microphone's run: 16 kHz PCM as it is heard, no words; reconnects when the connection
 * drops or the server is full, up to MAX_RECONNECTS times. */
async function startMic() {
  stopRun();
  resetSession();
  banner();
  const run = { kind: 'mic', fps: 60, words: [], stopped: false, t0: null };
  state.run = run;
  $('mic').textContent = '■ Stop the microphone';
  $('mic').classList.add('live');
  try {
    run.mic = await startMicrophone((buffer, capturedAt) => {
      if (!run.stream?.open) return;
      if (run.t0 === null) run.t0 = capturedAt;
      run.stream.sendAudio(buffer);
    });
  } catch (e) {
    stopRun();
    setStatus('error', 'microphone');
    banner('error', e instanceof MicrophoneError ? `Microphone: ${e.message}` : e.message);
    return;
  }
  run.heardAt = (seconds) => (run.t0 === null ? null : run.t0 + seconds * 1000);
  await micStream(run);
}

async function micStream(run) {
  while (!run.stopped) {
    try {
      const { stream, header } = await openStream({ sampleRate: 16000, encoding: 'PCM_S16LE', channels: 1, withoutWords: true });
      state.session = new Session();
      state.session.add(header);
      const algorithmic = onHeader(header);
      run.fps = header.fps;
      run.delay = algorithmic + playbackMargin();
      run.t0 = null;
      run.stream = stream;
      run.position = () => (run.t0 === null ? -1 : (performance.now() - run.t0) / 1000 - run.delay);
      setStatus('streaming', 'listening');
      if (state.reconnects) banner('info', 'Reconnected.');
      state.reconnects = 0;
      await readStream(stream, run);
      if (run.stopped) break;
    } catch (e) {
      if (run.stopped) break;
      const retry = e.retry || (e instanceof StreamError && [1006, 1013].includes(e.closeCode));
      if (!retry || state.reconnects >= MAX_RECONNECTS) {
        setStatus('error', e.kind === 'key' ? 'key needed' : 'error');
        banner(e.kind ?? 'error', streamErrorText(e));
        stopRun();
        return;
      }
      state.reconnects += 1;
      const wait = 1000 * 2 ** (state.reconnects - 1);
      setStatus('reconnecting', `reconnecting (${state.reconnects}/${MAX_RECONNECTS})`);
      banner('warn', `${streamErrorText(e)} — reconnecting in ${wait / 1000} s (attempt ${state.reconnects} of ${MAX_RECONNECTS}).`);
      await new Promise((r) => setTimeout(r, wait));
    }
  }
}

function stopRun() {
  const run = state.run;
  if (!run) return;
  run.stopped = true;
  run.mic?.stop();
  run.player?.stop();
  if (run.stream?.open) {
    if (run.kind === 'mic') run.stream.end();
    else run.stream.close();
  }
  state.run = null;
  $('mic').textContent = '● Start the microphone';
  $('mic').classList.remove('live');
  if (state.status !== 'error') setStatus('idle', 'idle');
}

// ---- files ---------------------------------------------------------------------------------

async function takeFiles(files) {
  const list = [...files];
  const wavFile = list.find((f) => /\.wav$/i.test(f.name));
  const transcriptFile = list.find((f) => /\.(textgrid|tsv|csv|json)$/i.test(f.name));
  const other = list.find((f) => f !== wavFile && f !== transcriptFile);
  if (other) return banner('error', `${other.name}: drop a WAV and, if you have one, its transcript (.TextGrid, .tsv or .json)`);
  try {
    const next = { ...(state.file ?? {}) };
    if (wavFile) {
      const bytes = await wavFile.arrayBuffer();
      next.wav = parseWav(bytes);
      next.bytes = bytes;
      next.name = wavFile.name;
      if (!transcriptFile) {
        next.words = [];
        next.transcriptName = null;
      }
    }
    if (transcriptFile) {
      next.words = parseTranscript(transcriptFile.name, await transcriptFile.text());
      next.transcriptName = transcriptFile.name;
    }
    if (!next.wav) throw new Error('drop the WAV too (the transcript alone has no sound)');
    state.file = { words: [], ...next };
    $('file-chosen').textContent = `${state.file.name} · ${state.file.wav.seconds.toFixed(1)} s, ${state.file.wav.sampleRate} Hz` + (state.file.transcriptName ? ` · ${state.file.transcriptName}: ${state.file.words.length} words` : ' · no transcript');
    $('file-chosen').classList.remove('muted');
    $('play').disabled = false;
    banner();
  } catch (e) {
    banner('error', `Bad file: ${e.message}`);
  }
}

function dropZone(zone, input, take) {
  zone.addEventListener('click', (e) => {
    if (e.target !== input) input.click();
  });
  input.addEventListener('change', () => input.files.length && take(input.files));
  zone.addEventListener('dragover', (e) => {
    e.preventDefault();
    zone.classList.add('over');
  });
  zone.addEventListener('dragleave', () => zone.classList.remove('over'));
  zone.addEventListener('drop', (e) => {
    e.preventDefault();
    zone.classList.remove('over');
    if (e.dataTransfer.files.length) take(e.dataTransfer.files);
  });
}

// ---- the animation loop --------------------------------------------------------------------

stage.run((dt) => {
  const run = state.run;
  const frames = state.session.frames;
  if (run?.position && frames.length) {
    const position = run.position();
    timeline.playhead = Math.min(Math.max(0, position), frames.length / run.fps);
    let index = Math.min(Math.floor(position * run.fps), frames.length - 1);
    while (index >= 0 && !frames[index]) index -= 1;
    if (index >= 0) {
      state.character?.apply(frames[index]);
      state.avatar?.joints.length && state.avatar.apply(frames[index]);
      state.framesShown = Math.max(state.framesShown, index + 1);
    }
  }
  state.avatar?.update(dt);
  timeline.draw();
});

// ---- wiring --------------------------------------------------------------------------------

dropZone($('file-drop'), $('file-input'), takeFiles);
dropZone($('avatar-drop'), $('avatar-input'), (files) => loadAvatar(files[0]));
$('avatar-reset').addEventListener('click', useBuiltIn);
$('play').addEventListener('click', () => state.file && playFile());
$('mic').addEventListener('click', () => (state.run?.kind === 'mic' ? stopRun() : startMic()));
$('download-bvh').addEventListener('click', () => downloadBvh(state.session));
$('download-glb').addEventListener('click', () => downloadGlb(state.session).catch((e) => banner('error', `GLB export failed: ${e.message}`)));
$('database').addEventListener('change', () => !state.run && previewSkeleton());

window.qpgesture = {
  state,
  /** World positions of the hands of whichever character shows. */
  hands() {
    if (state.avatar) return state.avatar.positions(['rightHand', 'leftHand']);
    return state.character?.positions(state.character.names.filter((n) => /hand$/i.test(n))) ?? {};
  },
  latencyMs: () => (state.latencies.length ? state.latencies.at(-1) * 1000 : null),
  /** How long a frame takes to render (a moving average) and at what pixel ratio. */
  rendering: () => ({ ms: stage.stats.renderMs, pixelRatio: stage.renderer.getPixelRatio() }),
};

/** GET /v1/info, the database menu and the skeleton: at the start and when the key changes. */
async function loadServer() {
  try {
    state.info = await fetchInfo(base, keyed());
  } catch (e) {
    const key = isKeyError(e);
    setStatus('error', key ? 'key needed' : 'offline');
    $('server-info').textContent = key ? 'the server needs an API key' : 'no server';
    banner(key ? 'key' : 'error', key ? keyText(e) : `Cannot reach the server at ${base}: ${e.message}`);
    return;
  }
  markApiKey(false);
  if ($('banner').classList.contains('key') || state.status === 'error') {
    banner();
    setStatus('idle', 'idle');
  }
  showDatabases(state.info);
  const db = state.info.databases.find((d) => d.isDefault);
  $('server-info').textContent = `qpgesture ${state.info.version} · ${state.info.databases.length} database${state.info.databases.length === 1 ? '' : 's'} · ${db ? `${(db.seconds / 60).toFixed(0)} min of motion` : ''}`;
  await previewSkeleton();
}

keepApiKey(() => !state.run && loadServer());
loadServer();
