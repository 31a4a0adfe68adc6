#!/usr/bin/env node
// Streams a WAV (and optionally its transcript) to a qpgesture server over the WebSocket and
// writes the gestures as a BVH file. Node 20 needs --experimental-websocket; Node 22 does not.
//   qpgesture-stream --wav speech.wav [--words speech.TextGrid] [--server http://localhost:8080]
//                    [--database NAME] [--seed N] [--target RIG] [--realtime] --out gestures.bvh
// A server with API keys takes the key from $QPGESTURE_API_KEY (or --api-key KEY, which other
// users of the machine can read in the process list).
import { readFileSync, writeFileSync } from 'node:fs';
import { parseArgs } from 'node:util';
import { GestureStream, Session, feedWav, parseTranscript, parseWav, toBvh, wavConfig } from '../src/index.js';

const { values } = parseArgs({
  options: {
    wav: { type: 'string' },
    words: { type: 'string' },
    server: { type: 'string', default: 'http://localhost:8080' },
    'api-key': { type: 'string' },
    database: { type: 'string', default: '' },
    seed: { type: 'string', default: '0' },
    target: { type: 'string', default: '' },
    realtime: { type: 'boolean', default: false },
    out: { type: 'string' },
    help: { type: 'boolean', short: 'h', default: false },
  },
});
if (values.help || !values.wav || !values.out) {
  console.error('usage: qpgesture-stream --wav FILE [--words FILE] [--server URL] [--api-key KEY] [--database NAME] [--seed N] [--target RIG] [--realtime] --out FILE.bvh');
  console.error('  the API key of a server that wants one: $QPGESTURE_API_KEY, or --api-key');
  process.exit(values.help ? 0 : 2);
}
// An empty variable is no key, as an unset one.
const apiKey = values['api-key'] ?? (process.env.QPGESTURE_API_KEY || null);

try {
  const wav = parseWav(readFileSync(values.wav));
  const words = values.words ? parseTranscript(values.words, readFileSync(values.words, 'utf8')) : [];
  const config = {
    ...wavConfig(wav),
    database: values.database,
    seed: values.seed,
    target: values.target,
    frameFormat: 'FRAME_FORMAT_QUATERNIONS',
    withoutWords: words.length === 0,
  };
  const stream = await GestureStream.open(values.server, config, { apiKey });
  const session = new Session();
  const feeding = feedWav(stream, wav, { words, realtime: values.realtime });
  for await (const message of stream) {
    session.add(message);
    if (message.type === 'step') console.error(`step ${message.index}: codes ${message.codes.join(' ')} (${message.modality})${message.context ? ` "${message.context}"` : ''}`);
    if (message.type === 'warning') console.error(`warning ${message.code}: ${message.message}`);
  }
  await feeding;
  writeFileSync(values.out, toBvh(session.header, session.contiguousFrames()));
  console.error(`${session.steps.length} steps, ${session.frames.length} frames -> ${values.out}`);
} catch (e) {
  console.error(`qpgesture-stream: ${e.code ? `${e.code}: ` : ''}${e.message}`);
  process.exit(1);
}
