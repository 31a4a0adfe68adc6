// The client in Node against a real server (started here; skipped, saying why, without the
// binary): a streamed WAV gives generate's BVH, the CLI writes it, errors carry the server's code.
import { after, before, describe, test } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { GestureStream, Session, StreamError, feedWav, parseWav, toBvh, wavConfig } from '../src/index.js';
import { makeTake, serverMissing, startServer } from '../../../web/tests/server.mjs';

const why = serverMissing() ?? (globalThis.WebSocket ? null : 'no global WebSocket (Node 20: run with --experimental-websocket)');
if (why) console.log(`SKIP client server tests: ${why}`);

const motion = (text) => text.split(/^MOTION$/m)[1].trim().split('\n').slice(2).map((l) => l.trim().split(/\s+/).map(Number));

describe('the JavaScript client against a server', { skip: why ?? false, timeout: 300000 }, () => {
  let server;
  let take;
  let work;
  before(async () => {
    work = mkdtempSync(join(tmpdir(), 'qpgesture-js-'));
    take = makeTake(work, 8);
    server = await startServer();
  });
  after(async () => {
    await server?.stop();
    if (work) rmSync(work, { recursive: true, force: true });
  });

  test('a WAV streamed as fast as allowed is the server\'s generate', async () => {
    const wav = parseWav(readFileSync(take.wav));
    const stream = await GestureStream.open(server.url, { ...wavConfig(wav), seed: '5', frameFormat: 'FRAME_FORMAT_QUATERNIONS', withoutWords: true });
    const session = new Session();
    const feeding = feedWav(stream, wav);
    const kinds = [];
    for await (const m of stream) kinds.push(session.add(m) && m.type);
    await feeding;
    assert.equal(kinds[0], 'header');
    assert.equal(kinds.at(-1), 'end');
    assert.ok(session.steps.length >= 8);
    const bvh = toBvh(session.header, session.contiguousFrames());
    const response = await fetch(`${server.url}/v1/generate?seed=5`, { method: 'POST', headers: { 'Content-Type': 'audio/wav' }, body: readFileSync(take.wav) });
    const expected = await response.text();
    const [a, b] = [motion(bvh), motion(expected)];
    assert.equal(a.length, b.length);
    const worst = Math.max(...a.flatMap((row, i) => row.map((v, k) => Math.min(Math.abs(v - b[i][k]), Math.abs(Math.abs(v - b[i][k]) - 360)))));
    assert.ok(worst < 0.01, `differs from generate by ${worst}°`);
  });

  test('the command line writes a BVH', () => {
    const out = join(work, 'cli.bvh');
    const bin = fileURLToPath(new URL('../bin/qpgesture-stream.mjs', import.meta.url));
    const r = spawnSync(process.execPath, [...process.execArgv, bin, '--wav', take.wav, ...(take.transcript ? ['--words', take.transcript] : []), '--server', server.url, '--out', out], { encoding: 'utf8' });
    assert.equal(r.status, 0, r.stderr);
    assert.match(r.stderr, /\d+ steps, \d+ frames ->/);
    assert.ok(motion(readFileSync(out, 'utf8')).length > 300);
  });

  test('a server error comes as a StreamError with its code and close code', async () => {
    const stream = await GestureStream.open(server.url, { sampleRate: 16000, encoding: 'PCM_S16LE', database: 'no-such-database' });
    await assert.rejects(async () => {
      for await (const m of stream) void m;
    }, (e) => e instanceof StreamError && e.code === 'not_found' && e.closeCode === 1008);
  });
});
