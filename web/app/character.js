// The built-in character, made from the stream's skeleton (the header's joints: names, parents,
// offsets; end sites from its skeleton BVH): a bone per joint, and per bone segment a capsule
// (torso, limbs), a rounded hand or a head, in shaded materials, plus static legs so that it
// stands. Any skeleton works; body parts are told apart by their joints' names.
import * as THREE from 'three';
import { parseSkeletonBvh } from 'qpgesture-client';

const material = (color, extra = {}) => new THREE.MeshStandardMaterial({ color, roughness: 0.6, metalness: 0, ...extra });
const MATERIALS = {
  skin: material(0xe0ac8a, { roughness: 0.55 }),
  shirt: material(0x3d6fd8, { roughness: 0.8 }),
  pants: material(0x2b2f3f, { roughness: 0.85 }),
  shoes: material(0x15171f, { roughness: 0.35 }),
  hair: material(0x2a1d17, { roughness: 0.7 }),
  eyes: material(0x1a1a22, { roughness: 0.1 }),
};

/** What a joint's segment looks like, by its name: [part, radius in metres, material]. */
function partOf(name) {
  const n = name.toLowerCase();
  if (/hand|wrist/.test(n)) return ['hand', 0.034, 'skin'];
  if (/head/.test(n)) return ['head', 0.1, 'skin'];
  if (/neck/.test(n)) return ['limb', 0.048, 'skin'];
  if (/forearm|lowerarm|elbow/.test(n)) return ['limb', 0.036, 'skin'];
  if (/shoulder|clavicle|collar/.test(n)) return ['limb', 0.052, 'shirt'];
  if (/arm/.test(n)) return ['limb', 0.044, 'shirt'];
  if (/leg|thigh|knee|calf|shin/.test(n)) return ['limb', 0.065, 'pants'];
  if (/foot|toe|ball/.test(n)) return ['limb', 0.045, 'shoes'];
  if (/hips|pelvis|root/.test(n)) return ['torso', 0.13, 'shirt'];
  if (/spine|chest|torso|back/.test(n)) return ['torso', 0.135, 'shirt'];
  return ['limb', 0.035, 'shirt'];
}

function shadowed(mesh) {
  mesh.castShadow = true;
  mesh.receiveShadow = true;
  return mesh;
}

/** A capsule from the bone's origin along `v` (in the bone's frame). */
function capsule(v, radius, mat, flatten = 1) {
  const length = v.length();
  const mesh = shadowed(new THREE.Mesh(new THREE.CapsuleGeometry(radius, Math.max(length - radius * 0.6, 0.001), 8, 20), MATERIALS[mat]));
  mesh.position.copy(v).multiplyScalar(0.5);
  mesh.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), v.clone().normalize());
  mesh.scale.set(1, 1, flatten);
  return mesh;
}

function head(v, radius) {
  const group = new THREE.Group();
  const up = v.clone().normalize();
  const r = Math.max(radius, v.length() * 0.55);
  const skull = shadowed(new THREE.Mesh(new THREE.SphereGeometry(r, 40, 28), MATERIALS.skin));
  skull.scale.set(0.92, 1.08, 1.0);
  const centre = v.clone().multiplyScalar(0.55);
  skull.position.copy(centre);
  group.add(skull);
  const hair = shadowed(new THREE.Mesh(new THREE.SphereGeometry(r * 1.04, 40, 20, 0, Math.PI * 2, 0, Math.PI * 0.52), MATERIALS.hair));
  hair.scale.copy(skull.scale);
  hair.position.copy(centre).addScaledVector(up, r * 0.06);
  hair.rotation.x = -0.35;
  group.add(hair);
  for (const side of [-1, 1]) {
    const eye = new THREE.Mesh(new THREE.SphereGeometry(r * 0.11, 16, 12), MATERIALS.eyes);
    eye.position.copy(centre).add(new THREE.Vector3(side * r * 0.36, r * 0.08, r * 0.9));
    group.add(eye);
  }
  const nose = shadowed(new THREE.Mesh(new THREE.SphereGeometry(r * 0.13, 16, 12), MATERIALS.skin));
  nose.position.copy(centre).add(new THREE.Vector3(0, -r * 0.12, r * 1.0));
  group.add(nose);
  return group;
}

/** The root and the spine joints above it up to the neck, following the child whose name says
 * spine, chest or neck. */
function spineChain(joints, bones) {
  const root = joints.findIndex((j) => j.parent < 0);
  if (root < 0) return [];
  const chain = [root];
  for (;;) {
    const last = chain.at(-1);
    if (/neck/i.test(joints[last].name)) break;
    const next = joints.findIndex((j) => j.parent === last && /spine|chest|neck/i.test(j.name));
    if (next < 0) break;
    chain.push(next);
  }
  return chain.map((i) => bones[i]);
}

/** Torso half-width and half-depth (m) at height t from the hips (0) to the neck (1). */
const PROFILE = [[0, 0.165, 0.11], [0.25, 0.145, 0.1], [0.5, 0.15, 0.105], [0.78, 0.175, 0.11], [0.93, 0.14, 0.09], [1, 0.065, 0.06]];

function profileAt(t) {
  const k = PROFILE.findIndex(([u]) => u >= t);
  if (k <= 0) return PROFILE[0].slice(1);
  const [u0, w0, d0] = PROFILE[k - 1];
  const [u1, w1, d1] = PROFILE[k];
  const f = (t - u0) / (u1 - u0);
  return [w0 + (w1 - w0) * f, d0 + (d1 - d0) * f];
}

/** One smooth torso skinned to the spine chain: elliptic rings along the chain's rest
 * positions, each vertex weighted between the two nearest spine joints. */
function torso(chain, bones) {
  const at = chain.map((b) => b.getWorldPosition(new THREE.Vector3()));
  const total = at.reduce((sum, p, i) => sum + (i ? p.distanceTo(at[i - 1]) : 0), 0);
  const RINGS = 28;
  const AROUND = 40;
  const positions = [];
  const skinIndex = [];
  const skinWeight = [];
  const indices = [];
  const lengths = at.map((p, i) => (i ? p.distanceTo(at[i - 1]) : 0)).map((_, i, a) => a.slice(0, i + 1).reduce((x, y) => x + y, 0));
  const start = -0.06;
  for (let r = 0; r <= RINGS; r += 1) {
    const t = start + (r / RINGS) * (1 - start);
    const along = Math.max(0, t) * total;
    let k = lengths.findIndex((l) => l >= along);
    if (k <= 0) k = 1;
    const f = Math.min(1, Math.max(0, (along - lengths[k - 1]) / Math.max(1e-6, lengths[k] - lengths[k - 1])));
    const centre = at[k - 1].clone().lerp(at[k], f);
    if (t < 0) centre.y += t * total;
    const [w, d] = profileAt(Math.max(0, t));
    const bone = [bones.indexOf(chain[k - 1]), bones.indexOf(chain[Math.min(k, chain.length - 1)])];
    const weight = k === chain.length - 1 ? [1 - f, f] : [1 - f * 0.5, f * 0.5];
    for (let a = 0; a < AROUND; a += 1) {
      const angle = (a / AROUND) * Math.PI * 2;
      positions.push(centre.x + Math.cos(angle) * w, centre.y, centre.z + Math.sin(angle) * d);
      skinIndex.push(bone[0], bone[1], 0, 0);
      skinWeight.push(weight[0], weight[1], 0, 0);
    }
  }
  for (let r = 0; r < RINGS; r += 1) {
    for (let a = 0; a < AROUND; a += 1) {
      const p = r * AROUND + a;
      const q = r * AROUND + ((a + 1) % AROUND);
      indices.push(p, p + AROUND, q, q, p + AROUND, q + AROUND);
    }
  }
  const bottom = positions.length / 3;
  positions.push(at[0].x, at[0].y + start * total, at[0].z);
  skinIndex.push(bones.indexOf(chain[0]), 0, 0, 0);
  skinWeight.push(1, 0, 0, 0);
  for (let a = 0; a < AROUND; a += 1) indices.push(bottom, a, (a + 1) % AROUND);
  const geometry = new THREE.BufferGeometry();
  geometry.setAttribute('position', new THREE.Float32BufferAttribute(positions, 3));
  geometry.setAttribute('skinIndex', new THREE.Uint16BufferAttribute(skinIndex, 4));
  geometry.setAttribute('skinWeight', new THREE.Float32BufferAttribute(skinWeight, 4));
  geometry.setIndex(indices);
  geometry.computeVertexNormals();
  const mesh = shadowed(new THREE.SkinnedMesh(geometry, MATERIALS.shirt));
  mesh.name = 'torso';
  mesh.frustumCulled = false;
  mesh.bind(new THREE.Skeleton(bones));
  return mesh;
}

/** Legs and shoes below the hips, for a skeleton without them. */
function legs(hipsHeight) {
  const group = new THREE.Group();
  for (const side of [-1, 1]) {
    const thigh = capsule(new THREE.Vector3(0, -hipsHeight * 0.5, 0), 0.075, 'pants');
    thigh.position.x = side * 0.1;
    thigh.position.y -= 0.02;
    const shin = capsule(new THREE.Vector3(0, -hipsHeight * 0.47, 0), 0.058, 'pants');
    shin.position.set(side * 0.1, -hipsHeight * 0.72, 0);
    const shoe = shadowed(new THREE.Mesh(new THREE.CapsuleGeometry(0.05, 0.14, 6, 16), MATERIALS.shoes));
    shoe.rotation.x = Math.PI / 2;
    shoe.position.set(side * 0.1, -hipsHeight + 0.045, 0.05);
    group.add(thigh, shin, shoe);
  }
  return group;
}

export class Character {
  /** `header`: the stream's header message. */
  constructor(header) {
    const units = Character.unitsOf(header.joints);
    this.root = new THREE.Group();
    this.root.name = 'qpgesture-character';
    this.bones = header.joints.map((j) => {
      const bone = new THREE.Bone();
      bone.name = j.name;
      bone.position.fromArray(j.offset).multiplyScalar(units);
      return bone;
    });
    this.names = header.joints.map((j) => j.name);
    header.joints.forEach((j, i) => (j.parent >= 0 ? this.bones[j.parent] : this.root).add(this.bones[i]));
    this.torsoChain = spineChain(header.joints, this.bones);
    let endSites = new Map();
    try {
      endSites = new Map(parseSkeletonBvh(header.skeletonBvh).joints.filter((j) => j.endSite).map((j) => [j.name, j.endSite]));
    } catch {
      // Without a readable skeleton BVH, leaves get no segment of their own.
    }
    header.joints.forEach((j, i) => {
      const children = header.joints.filter((c) => c.parent === i);
      const ends = children.map((c) => new THREE.Vector3().fromArray(c.offset).multiplyScalar(units));
      if (endSites.has(j.name)) ends.push(new THREE.Vector3().fromArray(endSites.get(j.name)).multiplyScalar(units));
      this.#dress(this.bones[i], j.name, ends, j.parent >= 0 ? header.joints[j.parent].name : null);
    });
    this.root.updateMatrixWorld(true);
    if (this.torsoChain.length >= 2) this.root.add(torso(this.torsoChain, this.bones));
    const box = new THREE.Box3().setFromObject(this.root);
    if (header.joints.some((j) => /leg|thigh|knee|foot|calf/i.test(j.name))) {
      // Its own legs: stand on the lowest point.
      this.root.position.y = -box.min.y;
    } else {
      const hipsHeight = Math.max(0.85, 0.95 - box.min.y);
      this.root.position.y = hipsHeight;
      this.root.add(legs(hipsHeight));
    }
    this.rest = this.bones.map((b) => b.quaternion.clone());
  }

  /** Metres per skeleton unit: centimetres when the rest pose spans more than 5 units. */
  static unitsOf(joints) {
    const reach = joints.reduce((m, j) => Math.max(m, Math.hypot(...j.offset)), 0);
    return reach > 5 ? 0.01 : 1;
  }

  #dress(bone, name, ends, parentName) {
    const [part, radius, mat] = partOf(name);
    // A joint past the head (HeadEnd, HeadTop) adds nothing; the torso is one skinned mesh.
    if (parentName !== null && partOf(parentName)[0] === 'head') return;
    if (part === 'torso' && this.torsoChain.includes(bone)) return;
    for (const v of ends) {
      if (v.length() < 1e-4) continue;
      if (part === 'head') bone.add(head(v, radius));
      else if (part === 'hand') bone.add(capsule(v, radius, 'skin', 0.55));
      else if (part === 'torso') bone.add(capsule(v, radius * (Math.abs(v.x) > Math.abs(v.y) ? 0.45 : 1), mat, 0.72));
      else bone.add(capsule(v, radius, mat));
    }
    if (part !== 'torso' && part !== 'head') {
      const ball = shadowed(new THREE.Mesh(new THREE.SphereGeometry(radius * 1.05, 20, 14), MATERIALS[mat]));
      bone.add(ball);
    }
  }

  /** A relaxed pose until frames come: the rest pose with the upper arms lowered (a T-pose's
   * arms, along ±X, turned down about Z). */
  idle() {
    this.bones.forEach((bone, i) => {
      bone.quaternion.copy(this.rest[i]);
      const side = /^left.*(upperarm|arm)$/i.test(bone.name) && !/fore|lower/i.test(bone.name) ? -1
        : /^right.*(upperarm|arm)$/i.test(bone.name) && !/fore|lower/i.test(bone.name) ? 1 : 0;
      if (side) bone.quaternion.multiply(new THREE.Quaternion().setFromAxisAngle(new THREE.Vector3(0, 0, 1), side * 1.22));
    });
  }

  /** Sets each bone from a frame of quaternions (w, x, y, z per joint, local). */
  apply(frame) {
    for (let i = 0; i < this.bones.length; i += 1) {
      const k = i * 4;
      if (k + 3 < frame.length) this.bones[i].quaternion.set(frame[k + 1], frame[k + 2], frame[k + 3], frame[k]).normalize();
    }
  }

  /** World positions of the named bones (for tests and the page's own checks). */
  positions(names) {
    this.root.updateMatrixWorld(true);
    return Object.fromEntries(names.map((n) => {
      const bone = this.bones[this.names.indexOf(n)];
      return [n, bone ? bone.getWorldPosition(new THREE.Vector3()).toArray() : null];
    }));
  }
}
