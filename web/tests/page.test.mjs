// The page in a real headless Chromium against a real server: the fake microphone and a dropped
// recording give steps, moving hands and a latency, with no console errors; downloads match the
// server's own output; bad input and a full server are said plainly; a dropped VRM moves. Against
// a server with API keys: without a key, or with a wrong one, the page says so; the key typed in
// its settings lets it stream, and stays in that tab alone.
import { after, before, describe, test } from 'node:test';
import assert from 'node:assert/strict';
import { mkdtempSync, readFileSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { basename, dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';
import { GestureStream } from '../../clients/js/src/index.js';
import { SHOTS, addKey, dropFiles, handTravel, launch, makeTake, missing, openPage, startServer } from './harness.mjs';

const why = missing();
if (why) console.log(`SKIP browser tests: ${why}`);

describe('the page', { skip: why ?? false, timeout: 600000 }, () => {
  let server;
  let browser;
  let take;
  let work;
  before(async () => {
    work = mkdtempSync(join(tmpdir(), 'qpgesture-page-'));
    take = makeTake(work, 10);
    server = await startServer(['--max-streams', '3']);
    browser = await launch(take.wav);
  });
  after(async () => {
    await browser?.close();
    await server?.stop();
    if (work) rmSync(work, { recursive: true, force: true });
  });

  const fileOf = (path, type) => ({ name: basename(path), bytes: readFileSync(path), type });
  const waitEnd = (page) => page.waitForFunction(() => window.qpgesture.state.session.end, null, { timeout: 60000 });

  test('the microphone: steps arrive, the hands move, the latency shows', async () => {
    const { page, problems } = await openPage(browser.context, server.url);
    await page.screenshot({ path: join(SHOTS, 'page-idle.png') });
    await page.click('#mic');
    await page.waitForFunction(() => window.qpgesture.state.session.steps.length >= 6 && window.qpgesture.state.framesShown > 60, null, { timeout: 30000 });
    const travel = await handTravel(page, 2000);
    const moved = Object.entries(travel).filter(([, m]) => m > 0.02);
    assert.ok(moved.length >= 1, `the hands did not move: ${JSON.stringify(travel)}`);
    const latency = await page.evaluate(() => window.qpgesture.latencyMs());
    const header = await page.evaluate(() => window.qpgesture.state.session.header);
    const algorithmic = (header.matchLookaheadSeconds + header.frameLookaheadSeconds) * 1000;
    // A frame cannot come before the audio it is made for plus the look-ahead: a smaller figure
    // would be a wrong clock, not a fast server.
    assert.ok(latency > algorithmic * 0.5, `latency ${latency} ms against ${algorithmic} ms algorithmic`);
    assert.match(await page.textContent('#latency'), /^\d+ ms$/);
    assert.ok(await page.locator('#steps li').count() >= 6);
    await page.screenshot({ path: join(SHOTS, 'page-microphone.png') });
    await page.click('#mic');
    await page.waitForFunction(() => window.qpgesture.state.session.end, null, { timeout: 20000 });
    assert.deepEqual(problems, []);
  });

  test('a dropped WAV with its transcript: words matched, hands move, in sync', async () => {
    assert.ok(take.transcript, 'synth-corpus wrote no transcript');
    const { page, problems } = await openPage(browser.context, server.url);
    await dropFiles(page, '#file-drop', [fileOf(take.wav, 'audio/wav'), fileOf(take.transcript, 'text/plain')]);
    await page.waitForFunction(() => !document.querySelector('#play').disabled);
    assert.match(await page.textContent('#file-chosen'), /\d+ words/);
    await page.click('#play');
    // From the first second of motion on, over most of the 10 s take: a window that ends before
    // the take does however late a loaded machine shows the first frames.
    await page.waitForFunction(() => window.qpgesture.state.framesShown > 60, null, { timeout: 30000 });
    await page.screenshot({ path: join(SHOTS, 'page-recording.png') });
    const travel = await handTravel(page, 5000);
    assert.ok(Object.values(travel).some((m) => m > 0.02), `the hands did not move: ${JSON.stringify(travel)}`);
    await waitEnd(page);
    const result = await page.evaluate(() => {
      const s = window.qpgesture.state.session;
      return { steps: s.steps.length, withWords: s.steps.filter((x) => x.context).length, frames: s.frames.length, end: s.end };
    });
    assert.ok(result.steps >= 15, `${result.steps} steps`);
    assert.ok(result.withWords >= 3, `only ${result.withWords} steps matched words`);
    assert.equal(result.end.words > 0, true);
    assert.equal(result.frames, Number(result.end.totalFrames));
    assert.match(await page.textContent('#latency'), /^\d+ ms$/);
    assert.deepEqual(problems, []);
  });

  test('a dropped WAV alone: the BVH download is the server\'s generate, the GLB holds the animation', async () => {
    const { page, problems } = await openPage(browser.context, server.url);
    await dropFiles(page, '#file-drop', [fileOf(take.wav, 'audio/wav')]);
    await page.click('#play');
    await waitEnd(page);
    const [bvhDownload] = await Promise.all([page.waitForEvent('download'), page.click('#download-bvh')]);
    const bvh = readFileSync(await bvhDownload.path(), 'utf8');
    const response = await fetch(`${server.url}/v1/generate?seed=0&format=bvh`, { method: 'POST', headers: { 'content-type': 'audio/wav' }, body: readFileSync(take.wav) });
    assert.equal(response.status, 200);
    const expected = await response.text();
    const motion = (text) => text.split(/^MOTION$/m)[1].trim().split('\n').slice(2).map((l) => l.trim().split(/\s+/).map(Number));
    const [got, want] = [motion(bvh), motion(expected)];
    assert.equal(got.length, want.length, 'frame counts');
    let worst = 0;
    got.forEach((row, i) => row.forEach((v, k) => {
      const d = Math.abs(v - want[i][k]);
      worst = Math.max(worst, Math.min(d, Math.abs(d - 360)));
    }));
    assert.ok(worst < 0.01, `the page's BVH differs from generate's by up to ${worst}°`);
    assert.equal(bvh.split(/^MOTION$/m)[0].trim(), expected.split(/^MOTION$/m)[0].trim(), 'hierarchies');

    const [glbDownload] = await Promise.all([page.waitForEvent('download'), page.click('#download-glb')]);
    const glb = readFileSync(await glbDownload.path());
    assert.equal(glb.readUInt32LE(0), 0x46546c67, 'glTF binary magic');
    const json = JSON.parse(glb.subarray(20, 20 + glb.readUInt32LE(12)).toString('utf8'));
    const header = await page.evaluate(() => window.qpgesture.state.session.header);
    assert.equal(json.animations.length, 1);
    assert.equal(json.animations[0].channels.length, header.joints.length);
    const input = json.accessors[json.animations[0].samplers[0].input];
    assert.equal(input.count, got.length);
    const names = new Set(json.nodes.map((n) => n.name));
    for (const j of header.joints) assert.ok(names.has(j.name), `${j.name} is not a node of the GLB`);
    assert.deepEqual(problems, []);
  });

  test('a bad file and a full server are said plainly', async () => {
    const { page } = await openPage(browser.context, server.url);
    await dropFiles(page, '#file-drop', [{ name: 'notes.wav', bytes: Buffer.from('these are not samples'), type: 'audio/wav' }]);
    await page.waitForFunction(() => !document.querySelector('#banner').hidden);
    assert.match(await page.textContent('#banner'), /Bad file: not a WAV file/);
    assert.equal(await page.isDisabled('#play'), true);

    await dropFiles(page, '#file-drop', [fileOf(take.wav, 'audio/wav')]);
    const config = { sampleRate: 16000, encoding: 'PCM_S16LE', withoutWords: true };
    const holders = [];
    for (let i = 0; i < 3; i += 1) {
      const s = await GestureStream.open(server.url, config);
      await s.next();
      holders.push(s);
    }
    await page.click('#play');
    await page.waitForFunction(() => /full/.test(document.querySelector('#banner').textContent), null, { timeout: 15000 });
    assert.match(await page.textContent('#banner'), /The server is full \(HTTP 429\): 3 of 3 streams/);
    assert.equal(await page.textContent('#status'), 'error');
    await page.screenshot({ path: join(SHOTS, 'page-full-server.png') });
    for (const s of holders) s.close();
  });

  test('a dropped VRM is driven through the vrm target and its hands move', async () => {
    const { page, problems } = await openPage(browser.context, server.url);
    const vrm = join(dirname(fileURLToPath(import.meta.url)), 'fixtures', 'test-avatar.vrm');
    await dropFiles(page, '#avatar-drop', [fileOf(vrm, 'model/gltf-binary')]);
    await page.waitForFunction(() => window.qpgesture.state.avatar, null, { timeout: 20000 });
    assert.match(await page.textContent('#avatar-name'), /test-avatar\.vrm \(VRM, target "vrm"\)/);
    const rest = await page.evaluate(() => window.qpgesture.hands());
    assert.ok(rest.rightHand && rest.leftHand, `the VRM's hands: ${JSON.stringify(rest)}`);
    await dropFiles(page, '#file-drop', [fileOf(take.wav, 'audio/wav')]);
    await page.click('#play');
    await page.waitForFunction(() => window.qpgesture.state.framesShown > 90, null, { timeout: 30000 });
    const header = await page.evaluate(() => window.qpgesture.state.session.header);
    assert.ok(header.joints.some((j) => j.name === 'rightHand'), 'the stream is not on the vrm rig');
    const bound = await page.evaluate(() => window.qpgesture.state.avatar.joints.filter(Boolean).length);
    assert.ok(bound >= 15, `only ${bound} of the stream's joints found a bone of the VRM`);
    const travel = await handTravel(page, 1500);
    assert.ok(Object.values(travel).some((m) => m > 0.02), `the VRM's hands did not move: ${JSON.stringify(travel)}`);
    assert.equal(await page.evaluate(() => window.qpgesture.state.character.root.visible), false);
    await page.screenshot({ path: join(SHOTS, 'page-vrm.png') });
    await waitEnd(page);
    assert.deepEqual(problems, []);
  });
});


describe('the page against a server with API keys', { skip: why ?? false, timeout: 300000 }, () => {
  let server;
  let browser;
  let take;
  let work;
  let key;
  let wrongKey;
  before(async () => {
    work = mkdtempSync(join(tmpdir(), 'qpgesture-page-keys-'));
    take = makeTake(work, 8);
    const file = join(work, 'keys.txt');
    key = addKey(file, 'page');
    // A key of the same form that is in no key file of the server.
    wrongKey = addKey(join(work, 'other-keys.txt'), 'elsewhere');
    server = await startServer(['--api-keys', file, '-v'], { logName: 'server-keys.log' });
    browser = await launch(take.wav);
  });
  after(async () => {
    await browser?.close();
    await server?.stop();
    if (work) rmSync(work, { recursive: true, force: true });
  });

  const bannerText = (page) => page.evaluate(() => document.querySelector('#banner').textContent);
  /** Waits for the key banner saying `pattern`. */
  const keyBanner = (page, pattern) => page.waitForFunction((source) => {
    const b = document.querySelector('#banner');
    return !b.hidden && b.classList.contains('key') && new RegExp(source).test(b.textContent);
  }, pattern.source, { timeout: 20000 });
  const typeKey = async (page, value) => {
    await page.fill('#api-key', value);
    await page.press('#api-key', 'Enter');
  };

  test('without a key the page says it needs one, the microphone too, and does not retry', async () => {
    const page = browser.context.pages()[0] ?? (await browser.context.newPage());
    const exceptions = [];
    page.on('pageerror', (e) => exceptions.push(e.message));
    await page.goto(server.url);
    await keyBanner(page, /needs an API key \(HTTP 401\): enter it under Settings → API key/);
    assert.equal(await page.textContent('#status'), 'key needed');
    const field = await page.evaluate(() => ({
      settingsOpen: document.querySelector('#settings').open,
      marked: document.querySelector('#api-key-label').classList.contains('needed'),
      focused: document.activeElement?.id,
      type: document.querySelector('#api-key').type,
    }));
    assert.deepEqual(field, { settingsOpen: true, marked: true, focused: 'api-key', type: 'password' });
    await page.screenshot({ path: join(SHOTS, 'page-key-needed.png') });

    await page.click('#mic');
    await page.waitForFunction(() => /Start the microphone/.test(document.querySelector('#mic').textContent), null, { timeout: 20000 });
    await keyBanner(page, /needs an API key/);
    assert.equal(await page.evaluate(() => window.qpgesture.state.reconnects), 0);
    assert.equal(await page.textContent('#status'), 'key needed');

    await typeKey(page, wrongKey);
    await keyBanner(page, /refused the API key \(HTTP 401\)/);
    await dropFiles(page, '#file-drop', [{ name: basename(take.wav), bytes: readFileSync(take.wav), type: 'audio/wav' }]);
    await page.click('#play');
    await keyBanner(page, /refused the API key/);
    assert.equal(await page.evaluate(() => window.qpgesture.state.session.steps.length), 0);
    const text = await page.evaluate(() => document.body.innerText + JSON.stringify(window.qpgesture.state.errors));
    assert.ok(!text.includes(wrongKey) && !page.url().includes(wrongKey), 'the key shows on the page or in its URL');
    assert.deepEqual(exceptions, []);
  });

  test('the right key typed into the settings streams, and stays in that tab only', async () => {
    // A new tab: the last one keeps the wrong key in its session storage.
    const page = await browser.context.newPage();
    const problems = [];
    page.on('pageerror', (e) => problems.push(e.message));
    await page.goto(server.url);
    await keyBanner(page, /needs an API key/);
    await typeKey(page, ` ${key} `);
    await page.waitForFunction(() => window.qpgesture.state.character && document.querySelector('#banner').hidden, null, { timeout: 30000 });
    assert.match(await page.textContent('#server-info'), /^qpgesture \d/);
    assert.equal(await page.textContent('#status'), 'idle');
    assert.equal(await page.evaluate(() => document.querySelector('#api-key-label').classList.contains('needed')), false);

    await dropFiles(page, '#file-drop', [{ name: basename(take.wav), bytes: readFileSync(take.wav), type: 'audio/wav' }]);
    await page.click('#play');
    await page.waitForFunction(() => window.qpgesture.state.framesShown > 120, null, { timeout: 30000 });
    await page.screenshot({ path: join(SHOTS, 'page-key-streaming.png') });
    await page.waitForFunction(() => window.qpgesture.state.session.end, null, { timeout: 60000 });
    const result = await page.evaluate(() => {
      const s = window.qpgesture.state.session;
      return { steps: s.steps.length, frames: s.frames.length, total: Number(s.end.totalFrames) };
    });
    assert.ok(result.steps >= 10, `${result.steps} steps`);
    assert.equal(result.frames, result.total);
    assert.match(await bannerText(page), /Stream ended/);

    const kept = await page.evaluate(() => ({ session: sessionStorage.getItem('qpgesture.apiKey'), local: localStorage.length, cookie: document.cookie }));
    assert.deepEqual(kept, { session: key, local: 0, cookie: '' });
    assert.ok(!page.url().includes(key));
    // The same tab again: the key is back in the field and the page loads as if typed.
    await page.reload();
    await page.waitForFunction(() => window.qpgesture.state.character && document.querySelector('#banner').hidden, null, { timeout: 30000 });
    assert.equal(await page.inputValue('#api-key'), key);
    // Another tab has no key.
    const other = await browser.context.newPage();
    await other.goto(server.url);
    await keyBanner(other, /needs an API key/);
    assert.equal(await other.inputValue('#api-key'), '');
    await other.close();
    assert.deepEqual(problems, []);
    const log = readFileSync(server.log, 'utf8');
    assert.ok(!log.includes(key) && !log.includes(wrongKey), 'a key is in the server\'s (debug) log');
  });
});
