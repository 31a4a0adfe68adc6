// Writes fixtures/test-avatar.vrm: a small valid VRM 1.0 file (a glTF 2.0 binary with the
// VRMC_vrm extension) made for the browser tests: a T-posed humanoid of boxes, one per bone,
// skinned rigidly to its bone, with every VRM 1.0 required humanoid bone plus chest, neck and
// shoulders, in metres, facing +Z. Run: node tests/make-test-vrm.mjs (deterministic output).
import { writeFileSync, mkdirSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

/** [VRM bone name, parent, offset from the parent (m), box half-size (m), colour]. */
const BONES = [
  ['hips', null, [0, 0.95, 0], [0.14, 0.07, 0.09], [0.2, 0.25, 0.4]],
  ['spine', 'hips', [0, 0.1, 0], [0.13, 0.07, 0.085], [0.25, 0.45, 0.8]],
  ['chest', 'spine', [0, 0.14, 0], [0.15, 0.1, 0.095], [0.25, 0.45, 0.8]],
  ['neck', 'chest', [0, 0.2, 0], [0.04, 0.04, 0.04], [0.9, 0.72, 0.6]],
  ['head', 'neck', [0, 0.08, 0], [0.09, 0.11, 0.1], [0.9, 0.72, 0.6]],
  ...['left', 'right'].flatMap((side) => {
    const s = side === 'left' ? 1 : -1;
    return [
      [`${side}Shoulder`, 'chest', [0.04 * s, 0.17, 0], [0.05, 0.03, 0.03], [0.25, 0.45, 0.8]],
      [`${side}UpperArm`, `${side}Shoulder`, [0.1 * s, 0, 0], [0.13, 0.04, 0.04], [0.25, 0.45, 0.8]],
      [`${side}LowerArm`, `${side}UpperArm`, [0.26 * s, 0, 0], [0.12, 0.035, 0.035], [0.9, 0.72, 0.6]],
      [`${side}Hand`, `${side}LowerArm`, [0.24 * s, 0, 0], [0.08, 0.015, 0.045], [0.9, 0.72, 0.6]],
      [`${side}UpperLeg`, 'hips', [0.09 * s, -0.05, 0], [0.06, 0.2, 0.06], [0.15, 0.15, 0.2]],
      [`${side}LowerLeg`, `${side}UpperLeg`, [0, -0.42, 0], [0.05, 0.2, 0.05], [0.15, 0.15, 0.2]],
      [`${side}Foot`, `${side}LowerLeg`, [0, -0.42, 0], [0.05, 0.03, 0.1], [0.08, 0.08, 0.1]],
    ];
  }),
];

/** Where a bone's box sits relative to the bone: halfway along its extent, away from the parent. */
function boxCentre(name, half) {
  if (/Hand|LowerArm|UpperArm|Shoulder/.test(name)) return [(name.startsWith('left') ? 1 : -1) * half[0], 0, 0];
  if (/Leg/.test(name)) return [0, -half[1], 0];
  if (/Foot/.test(name)) return [0, -0.02, 0.05];
  return [0, half[1], 0];
}

function build() {
  const index = new Map(BONES.map(([n], i) => [n, i]));
  const world = [];
  BONES.forEach(([, parent, offset], i) => {
    const p = parent === null ? [0, 0, 0] : world[index.get(parent)];
    world[i] = offset.map((v, k) => v + p[k]);
  });
  const positions = [];
  const normals = [];
  const joints = [];
  const weights = [];
  const indices = [];
  const colours = [];
  const FACES = [
    [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
    [[-1, 0, 0], [0, 0, 1], [0, 1, 0]],
    [[0, 1, 0], [0, 0, 1], [1, 0, 0]],
    [[0, -1, 0], [1, 0, 0], [0, 0, 1]],
    [[0, 0, 1], [1, 0, 0], [0, 1, 0]],
    [[0, 0, -1], [0, 1, 0], [1, 0, 0]],
  ];
  BONES.forEach(([name, , , half, colour], b) => {
    const c = boxCentre(name, half).map((v, k) => v + world[b][k]);
    for (const [n, u, v] of FACES) {
      const base = positions.length / 3;
      for (const [su, sv] of [[-1, -1], [1, -1], [1, 1], [-1, 1]]) {
        for (let k = 0; k < 3; k += 1) positions.push(c[k] + half[k] * (n[k] + su * u[k] + sv * v[k]));
        normals.push(...n);
        joints.push(b, 0, 0, 0);
        weights.push(1, 0, 0, 0);
        colours.push(...colour, 1);
      }
      indices.push(base, base + 1, base + 2, base, base + 2, base + 3);
    }
  });
  const inverseBind = BONES.flatMap((_, b) => [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, -world[b][0], -world[b][1], -world[b][2], 1]);

  const chunks = [];
  const views = [];
  const accessors = [];
  let length = 0;
  const add = (typed, accessor, target) => {
    const bytes = new Uint8Array(typed.buffer, typed.byteOffset, typed.byteLength);
    views.push({ buffer: 0, byteOffset: length, byteLength: bytes.length, ...(target ? { target } : {}) });
    chunks.push(bytes);
    length += bytes.length;
    const pad = (4 - (length % 4)) % 4;
    if (pad) {
      chunks.push(new Uint8Array(pad));
      length += pad;
    }
    accessors.push({ bufferView: views.length - 1, ...accessor });
    return accessors.length - 1;
  };
  const min = [0, 1, 2].map((k) => Math.min(...positions.filter((_, i) => i % 3 === k)));
  const max = [0, 1, 2].map((k) => Math.max(...positions.filter((_, i) => i % 3 === k)));
  const vertexCount = positions.length / 3;
  const attributes = {
    POSITION: add(new Float32Array(positions), { componentType: 5126, count: vertexCount, type: 'VEC3', min, max }, 34962),
    NORMAL: add(new Float32Array(normals), { componentType: 5126, count: vertexCount, type: 'VEC3' }, 34962),
    COLOR_0: add(new Float32Array(colours), { componentType: 5126, count: vertexCount, type: 'VEC4' }, 34962),
    JOINTS_0: add(new Uint16Array(joints), { componentType: 5123, count: vertexCount, type: 'VEC4' }, 34962),
    WEIGHTS_0: add(new Float32Array(weights), { componentType: 5126, count: vertexCount, type: 'VEC4' }, 34962),
  };
  const indexAccessor = add(new Uint16Array(indices), { componentType: 5123, count: indices.length, type: 'SCALAR' }, 34963);
  const ibm = add(new Float32Array(inverseBind), { componentType: 5126, count: BONES.length, type: 'MAT4' });

  const nodes = BONES.map(([name, , offset]) => ({ name, translation: offset }));
  BONES.forEach(([, parent], i) => {
    if (parent !== null) (nodes[index.get(parent)].children ??= []).push(i);
  });
  const meshNode = nodes.push({ name: 'body', mesh: 0, skin: 0 }) - 1;
  const humanBones = Object.fromEntries(BONES.map(([name], i) => [name, { node: i }]));
  const json = {
    asset: { version: '2.0', generator: 'qpgesture web/tests/make-test-vrm.mjs' },
    extensionsUsed: ['VRMC_vrm'],
    extensions: {
      VRMC_vrm: {
        specVersion: '1.0',
        meta: {
          name: 'qpgesture test avatar',
          version: '1',
          authors: ['qpgesture'],
          licenseUrl: 'https://vrm.dev/licenses/1.0/',
          avatarPermission: 'everyone',
          commercialUsage: 'corporation',
          allowExcessivelyViolentUsage: true,
          allowExcessivelySexualUsage: false,
          allowPoliticalOrReligiousUsage: true,
          allowAntisocialOrHateUsage: false,
          creditNotation: 'unnecessary',
          allowRedistribution: true,
          modification: 'allowModificationRedistribution',
        },
        humanoid: { humanBones },
      },
    },
    scene: 0,
    scenes: [{ nodes: [0, meshNode] }],
    nodes,
    meshes: [{ name: 'body', primitives: [{ attributes, indices: indexAccessor, material: 0 }] }],
    materials: [{ name: 'body', pbrMetallicRoughness: { baseColorFactor: [1, 1, 1, 1], metallicFactor: 0, roughnessFactor: 0.7 } }],
    skins: [{ joints: BONES.map((_, i) => i), inverseBindMatrices: ibm, skeleton: 0 }],
    buffers: [{ byteLength: length }],
    bufferViews: views,
    accessors,
  };
  return glb(json, chunks, length);
}

function glb(json, chunks, binLength) {
  let text = new TextEncoder().encode(JSON.stringify(json));
  const jsonPad = (4 - (text.length % 4)) % 4;
  const jsonBytes = new Uint8Array(text.length + jsonPad).fill(0x20);
  jsonBytes.set(text);
  text = jsonBytes;
  const total = 12 + 8 + text.length + 8 + binLength;
  const out = new Uint8Array(total);
  const view = new DataView(out.buffer);
  view.setUint32(0, 0x46546c67, true);
  view.setUint32(4, 2, true);
  view.setUint32(8, total, true);
  view.setUint32(12, text.length, true);
  view.setUint32(16, 0x4e4f534a, true);
  out.set(text, 20);
  let at = 20 + text.length;
  view.setUint32(at, binLength, true);
  view.setUint32(at + 4, 0x004e4942, true);
  at += 8;
  for (const c of chunks) {
    out.set(c, at);
    at += c.length;
  }
  return out;
}

const here = dirname(fileURLToPath(import.meta.url));
mkdirSync(join(here, 'fixtures'), { recursive: true });
const bytes = build();
writeFileSync(join(here, 'fixtures', 'test-avatar.vrm'), bytes);
console.log(`fixtures/test-avatar.vrm: ${bytes.length} bytes, ${BONES.length} humanoid bones`);
