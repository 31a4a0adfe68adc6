// The client against a real server with API keys (a key file made by `qpgesture keys add`):
// no key and a wrong key are refused with errors that say so, without the key in them; the
// right key streams a WAV to its end, over the subprotocol a browser would use; a key past its
// streams is told apart from a wrong one; the command line takes its key from the environment.
import { after, before, describe, test } from 'node:test';
import assert from 'node:assert/strict';
import { spawnSync } from 'node:child_process';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { GestureStream, Session, StreamError, feedWav, fetchInfo, parseWav, wavConfig } from '../src/index.js';
import { addKey, makeTake, serverMissing, startServer } from '../../../web/tests/server.mjs';

const why = serverMissing() ?? (globalThis.WebSocket ? null : 'no global WebSocket (Node 20: run with --experimental-websocket)');
if (why) console.log(`SKIP client API key tests: ${why}`);

const CONFIG = { sampleRate: 16000, encoding: 'PCM_S16LE', withoutWords: true };

describe('the JavaScript client against a server with API keys', { skip: why ?? false, timeout: 300000 }, () => {
  let server;
  let take;
  let work;
  let keys;
  let wrongKey;
  before(async () => {
    work = mkdtempSync(join(tmpdir(), 'qpgesture-js-keys-'));
    take = makeTake(work, 8);
    const file = join(work, 'keys.txt');
    keys = { full: addKey(file, 'full'), one: addKey(file, 'one', '--streams', '1') };
    // A key of the same form that is in no key file.
    wrongKey = addKey(join(work, 'other-keys.txt'), 'elsewhere');
    server = await startServer(['--api-keys', file, '-v'], { logName: 'server-js-keys.log' });
  });
  after(async () => {
    await server?.stop();
    if (work) rmSync(work, { recursive: true, force: true });
  });

  const refusal = (pattern, key) => (e) => {
    assert.ok(e instanceof StreamError, `not a StreamError: ${e}`);
    assert.equal(e.code, 'unauthenticated');
    assert.equal(e.status, 401);
    assert.match(e.message, pattern);
    if (key) assert.ok(!e.message.includes(key), 'the key is in the message');
    return true;
  };

  test('GET /v1/info: no key and a wrong key get 401, the right key the info', async () => {
    await assert.rejects(fetchInfo(server.url), refusal(/needs an API key/));
    await assert.rejects(fetchInfo(server.url, { apiKey: wrongKey }), refusal(/refused the API key/, wrongKey));
    const info = await fetchInfo(server.url, { apiKey: keys.full });
    assert.ok(info.databases.some((d) => d.isDefault), JSON.stringify(info.databases));
  });

  test('a stream without a key, or with a wrong one, is refused and the error says why', async () => {
    await assert.rejects(GestureStream.open(server.url, CONFIG), refusal(/could not open ws:\/\/.*: the server needs an API key/));
    await assert.rejects(GestureStream.open(server.url, CONFIG, { apiKey: wrongKey }), refusal(/refused the API key/, wrongKey));
  });

  test('a key that cannot be a subprotocol is refused before connecting, without being echoed', () => {
    for (const bad of [`${keys.full}\n`, `Bearer ${keys.full}`, `${keys.full},x`, 'clé']) {
      assert.throws(() => GestureStream.open(server.url, CONFIG, { apiKey: bad }), (e) => {
        assert.equal(e.code, 'bad_api_key');
        assert.match(e.message, /cannot hold/);
        assert.ok(!e.message.includes(bad.trim()), e.message);
        return true;
      });
    }
  });

  test('the right key streams a WAV to its end', async () => {
    const wav = parseWav(readFileSync(take.wav));
    const stream = await GestureStream.open(server.url, { ...wavConfig(wav), seed: '3', frameFormat: 'FRAME_FORMAT_QUATERNIONS', withoutWords: true }, { apiKey: keys.full });
    const session = new Session();
    const feeding = feedWav(stream, wav);
    const kinds = [];
    for await (const m of stream) kinds.push(session.add(m) && m.type);
    await feeding;
    assert.equal(kinds[0], 'header');
    assert.equal(kinds.at(-1), 'end');
    assert.equal(stream.closed.code, 1000);
    assert.ok(session.steps.length >= 5, `${session.steps.length} steps`);
    assert.equal(session.contiguousFrames().length, Number(session.end.totalFrames));
  });

  test('a key whose streams are all open is told apart from a wrong key', async () => {
    const holder = await GestureStream.open(server.url, CONFIG, { apiKey: keys.one });
    assert.equal((await holder.next()).type, 'header');
    try {
      await assert.rejects(GestureStream.open(server.url, CONFIG, { apiKey: keys.one }), (e) => {
        assert.equal(e.code, 'connect_failed');
        assert.match(e.message, /the API key's streams may all be open \(429\)/);
        assert.ok(e.info?.limits, 'no /v1/info with the error');
        assert.ok(!e.message.includes(keys.one));
        return true;
      });
      // Another key is not held up by that one's quota.
      const other = await GestureStream.open(server.url, CONFIG, { apiKey: keys.full });
      assert.equal((await other.next()).type, 'header');
      other.close();
    } finally {
      holder.close();
    }
  });

  test('the command line takes its key from QPGESTURE_API_KEY and says when one is missing', () => {
    const bin = fileURLToPath(new URL('../bin/qpgesture-stream.mjs', import.meta.url));
    const out = join(work, 'cli.bvh');
    const run = (env, ...extra) => spawnSync(process.execPath, [...process.execArgv, bin, '--wav', take.wav, '--server', server.url, '--out', out, ...extra], {
      encoding: 'utf8',
      env: { ...process.env, QPGESTURE_API_KEY: '', ...env },
    });
    const missing = run({});
    assert.equal(missing.status, 1, missing.stderr);
    assert.match(missing.stderr, /unauthenticated: .*needs an API key/);
    const wrong = run({}, '--api-key', wrongKey);
    assert.equal(wrong.status, 1, wrong.stderr);
    assert.match(wrong.stderr, /refused the API key/);
    assert.ok(!wrong.stderr.includes(wrongKey));
    const right = run({ QPGESTURE_API_KEY: keys.full });
    assert.equal(right.status, 0, right.stderr);
    assert.match(right.stderr, /\d+ steps, \d+ frames ->/);
    assert.match(readFileSync(out, 'utf8'), /^HIERARCHY/);
  });

  test('no key reaches the server\'s (debug) log', () => {
    const log = readFileSync(server.log, 'utf8');
    assert.match(log, /API keys/);
    for (const k of [...Object.values(keys), wrongKey]) assert.ok(!log.includes(k), 'a key is in the log');
  });
});
