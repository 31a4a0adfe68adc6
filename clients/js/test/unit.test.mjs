// The client's parsers and writers, without a server.
import { test } from 'node:test';
import assert from 'node:assert/strict';
import { authHeaders, checkApiKey, parseTranscript, parseWav, quatToEuler, toBvh, parseSkeletonBvh, Session, streamUrl } from '../src/index.js';

const LONG = `File type = "ooTextFile"
Object class = "TextGrid"

xmin = 0
xmax = 2.5
tiers? <exists>
size = 2
item []:
    item [1]:
        class = "IntervalTier"
        name = "phones"
        xmin = 0
        xmax = 2.5
        intervals: size = 1
        intervals [1]:
            xmin = 0
            xmax = 2.5
            text = "AH0"
    item [2]:
        class = "IntervalTier"
        name = "Words"
        xmin = 0
        xmax = 2.5
        intervals: size = 3
        intervals [1]:
            xmin = 0
            xmax = 1
            text = ""
        intervals [2]:
            xmin = 1
            xmax = 1.75
            text = "say ""hi"""
        intervals [3]:
            xmin = 1.75
            xmax = 2.5
            text = "there"
`;
const SHORT = 'File type = "ooTextFile"\nObject class = "TextGrid"\n\n0\n2.5\n<exists>\n1\n"IntervalTier"\n"utterance"\n0\n2.5\n2\n0\n1.25\n"hello" ! a comment\n1.25\n2.5\n"wörld"\n';

test('TextGrid, long and short formats, as the server reads them', () => {
  assert.deepEqual(parseTranscript('a.TextGrid', LONG), [
    { text: 'say "hi"', start: 1, end: 1.75 },
    { text: 'there', start: 1.75, end: 2.5 },
  ]);
  assert.deepEqual(parseTranscript('a.textgrid', SHORT), [
    { text: 'hello', start: 0, end: 1.25 },
    { text: 'wörld', start: 1.25, end: 2.5 },
  ]);
  assert.throws(() => parseTranscript('a.TextGrid', LONG.slice(0, 400)), /a\.TextGrid:\d+: expected/);
});

test('TSV with a header, commas and silence labels; JSON in both forms', () => {
  assert.deepEqual(parseTranscript('w.tsv', 'start\tend\tword\n0.5\t0.9\thello\n\n1.0\t1.2\tsil\r\n1.2\t1.6\tthere\n'), [
    { text: 'hello', start: 0.5, end: 0.9 },
    { text: 'there', start: 1.2, end: 1.6 },
  ]);
  assert.deepEqual(parseTranscript('w.csv', '0.1,0.2,one, two\n'), [{ text: 'one, two', start: 0.1, end: 0.2 }]);
  assert.throws(() => parseTranscript('w.tsv', '0\t1\ta\nx\ty\tb\n'), /w\.tsv:2:/);
  const words = [{ word: 'b', start: 1, end: 2 }, { text: 'a', start: 0, end: 1, confidence: 0.9 }];
  assert.deepEqual(parseTranscript('w.json', JSON.stringify(words)).map((w) => w.text), ['a', 'b']);
  assert.deepEqual(parseTranscript('w.json', JSON.stringify({ words, speaker: 1 })).length, 2);
  assert.throws(() => parseTranscript('w.json', '{"x":1}'), /"words" list/);
  assert.throws(() => parseTranscript('w.json', '[{"word":"a","start":2,"end":1}]'), /start <= end/);
  assert.throws(() => parseTranscript('w.doc', ''), /not a transcript/);
});

function wavBytes({ rate = 16000, channels = 1, bits = 16, format = 1, samples }) {
  const width = bits / 8;
  const data = new ArrayBuffer(samples.length * width);
  const view = new DataView(data);
  samples.forEach((s, i) => {
    if (format === 3) view.setFloat32(i * 4, s, true);
    else if (bits === 16) view.setInt16(i * 2, Math.round(s * 32767), true);
    else if (bits === 24) {
      const v = Math.round(s * 8388607);
      view.setUint8(i * 3, v & 255);
      view.setUint8(i * 3 + 1, (v >> 8) & 255);
      view.setUint8(i * 3 + 2, (v >> 16) & 255);
    }
  });
  const header = new DataView(new ArrayBuffer(44));
  const put = (at, s) => [...s].forEach((c, i) => header.setUint8(at + i, c.charCodeAt(0)));
  put(0, 'RIFF');
  header.setUint32(4, 36 + data.byteLength, true);
  put(8, 'WAVE');
  put(12, 'fmt ');
  header.setUint32(16, 16, true);
  header.setUint16(20, format, true);
  header.setUint16(22, channels, true);
  header.setUint32(24, rate, true);
  header.setUint32(28, rate * channels * width, true);
  header.setUint16(32, channels * width, true);
  header.setUint16(34, bits, true);
  put(36, 'data');
  header.setUint32(40, data.byteLength, true);
  const out = new Uint8Array(44 + data.byteLength);
  out.set(new Uint8Array(header.buffer), 0);
  out.set(new Uint8Array(data), 44);
  return out;
}

test('WAV: 16-bit PCM passes through, others become floats, bad files say why', () => {
  const pcm = parseWav(wavBytes({ rate: 22050, channels: 2, samples: [0, 0.5, -0.5, 1] }));
  assert.equal(pcm.encoding, 'PCM_S16LE');
  assert.deepEqual([pcm.sampleRate, pcm.channels, pcm.frames], [22050, 2, 2]);
  assert.equal(pcm.data.length, 8);
  const f24 = parseWav(wavBytes({ bits: 24, samples: [0.25, -0.75] }));
  assert.equal(f24.encoding, 'PCM_F32LE');
  const floats = new Float32Array(f24.data.buffer, f24.data.byteOffset, 2);
  assert.ok(Math.abs(floats[0] - 0.25) < 1e-6 && Math.abs(floats[1] + 0.75) < 1e-6);
  assert.throws(() => parseWav(new TextEncoder().encode('hello world, not a wav')), /not a WAV/);
  const noData = wavBytes({ samples: [] }).slice(0, 36);
  assert.throws(() => parseWav(noData), /without a data chunk/);
});

/** R_a R_b R_c as a quaternion (w, x, y, z), angles in degrees. */
function fromEuler(order, degrees) {
  const about = (axis, deg) => {
    const h = (deg * Math.PI) / 360;
    const q = [Math.cos(h), 0, 0, 0];
    q[1 + 'XYZ'.indexOf(axis)] = Math.sin(h);
    return q;
  };
  const mul = ([aw, ax, ay, az], [bw, bx, by, bz]) => [
    aw * bw - ax * bx - ay * by - az * bz,
    aw * bx + ax * bw + ay * bz - az * by,
    aw * by - ax * bz + ay * bw + az * bx,
    aw * bz + ax * by - ay * bx + az * bw,
  ];
  return [...order].reduce((q, axis, i) => mul(q, about(axis, degrees[i])), [1, 0, 0, 0]);
}

test('quaternions to Euler angles in every channel order', () => {
  for (const order of ['XYZ', 'XZY', 'YXZ', 'YZX', 'ZXY', 'ZYX']) {
    const angles = [25, -40, 70];
    const back = quatToEuler(fromEuler(order, angles), order);
    back.forEach((a, i) => assert.ok(Math.abs(a - angles[i]) < 1e-9, `${order}: ${back} for ${angles}`));
  }
  const lock = quatToEuler(fromEuler('ZXY', [10, 90, 0]), 'ZXY');
  assert.ok(Math.abs(lock[1] - 90) < 1e-6 && lock[2] === 0);
});

const SKELETON = `HIERARCHY
ROOT Hips
{
\tOFFSET 0.000000 0.000000 0.000000
\tCHANNELS 6 Xposition Yposition Zposition Xrotation Yrotation Zrotation
\tJOINT Arm
\t{
\t\tOFFSET 10.000000 0.000000 0.000000
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 5.000000 0.000000 0.000000
\t\t}
\t}
}
MOTION
Frames: 1
Frame Time: 0.016667
0.000000 95.000000 0.000000 0.000000 0.000000 0.000000 0.000000 0.000000 0.000000
`;

test('BVH from a header and quaternion frames keeps the hierarchy and each order', () => {
  const parsed = parseSkeletonBvh(SKELETON);
  assert.deepEqual(parsed.joints.map((j) => [j.name, j.parent, j.channels.length]), [['Hips', -1, 6], ['Arm', 0, 3]]);
  assert.deepEqual(parsed.joints[1].endSite, [5, 0, 0]);
  const header = { fps: 60, skeletonBvh: SKELETON, joints: [{ name: 'Arm' }, { name: 'Hips' }] };
  const frame = [...fromEuler('ZXY', [30, -20, 10]), ...fromEuler('XYZ', [1, 2, 3])];
  const bvh = toBvh(header, [frame, frame]);
  assert.ok(bvh.startsWith('HIERARCHY\nROOT Hips'));
  const lines = bvh.trim().split('\n');
  assert.equal(lines.at(-4), 'Frames: 2');
  assert.equal(lines.at(-3), 'Frame Time: 0.016667');
  assert.equal(lines.at(-2).split(' ').length, 9);
  assert.deepEqual(lines.at(-1).split(' ').map(Number), [0, 95, 0, 1, 2, 3, 30, -20, 10]);
  assert.throws(() => toBvh({ ...header, joints: [{ name: 'Hips' }] }, [frame]), /Arm of the skeleton BVH is not in the header/);
});

test('a session keeps frames by index and notices gaps', () => {
  const s = new Session();
  s.add({ type: 'header', fps: 60 });
  assert.deepEqual(s.add({ type: 'step', framesStart: '0', frames: [[1], [2]] }), [0, 2]);
  assert.deepEqual(s.add({ type: 'end', framesStart: 2, frames: [[3]] }), [2, 3]);
  assert.deepEqual(s.contiguousFrames(), [[1], [2], [3]]);
  s.add({ type: 'step', framesStart: 5, frames: [[6]] });
  assert.throws(() => s.contiguousFrames(), /frame 3 never came/);
  assert.equal(streamUrl('http://h:8080'), 'ws://h:8080/v1/stream');
  assert.equal(streamUrl('https://h/x'), 'wss://h/v1/stream');
});

test('an API key is an HTTP token, refused otherwise without being echoed', () => {
  assert.equal(checkApiKey(undefined), null);
  assert.equal(checkApiKey(null), null);
  const key = `qpg_${'0123456789abcdef'.repeat(4)}`;
  assert.equal(checkApiKey(key), key);
  assert.equal(checkApiKey("A-z.0_9~!#$%&'*+^`|"), "A-z.0_9~!#$%&'*+^`|");
  assert.deepEqual(authHeaders(key), { authorization: `Bearer ${key}` });
  assert.deepEqual(authHeaders(null), {});
  const refused = (value, pattern) => assert.throws(() => checkApiKey(value), (e) => {
    assert.equal(e.code, 'bad_api_key');
    assert.match(e.message, pattern);
    if (typeof value === 'string' && value.length > 2) assert.ok(!e.message.includes(value.trim()), e.message);
    return true;
  });
  refused('', /empty/);
  refused(42, /must be a string, not number/);
  refused(`${key} `, new RegExp(`a space or line break at position ${key.length + 1} of ${key.length + 1}`));
  refused(`${key}\n`, /a space or line break/);
  refused('sk,second', /a character at position 3 of 9/);
  refused('sk"quoted"', /a character at position 3/);
  refused('ключ-key', /a character at position 1 of 8/);
  assert.throws(() => authHeaders('a b'), /bad_api_key|cannot hold/);
});
