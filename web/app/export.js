// Downloads of the session: BVH (built from the header's skeleton and the quaternion frames by
// the client module) and GLB (the built-in character with the session as its animation,
// through three.js's GLTFExporter).
import * as THREE from 'three';
import { GLTFExporter } from 'three/addons/exporters/GLTFExporter.js';
import { toBvh } from 'qpgesture-client';
import { Character } from './character.js';

function save(blob, name) {
  const url = URL.createObjectURL(blob);
  const a = document.createElement('a');
  a.href = url;
  a.download = name;
  document.body.append(a);
  a.click();
  a.remove();
  setTimeout(() => URL.revokeObjectURL(url), 10000);
}

const stamp = () => new Date().toISOString().slice(0, 19).replace(/[:T]/g, '-');

export function downloadBvh(session) {
  const text = toBvh(session.header, session.contiguousFrames());
  save(new Blob([text], { type: 'text/plain' }), `qpgesture-${stamp()}.bvh`);
}

/** The session's frames as an AnimationClip on the character's bones. */
export function clipOf(session, character) {
  const frames = session.contiguousFrames();
  const fps = session.header.fps;
  const times = Float32Array.from(frames, (_, i) => i / fps);
  const tracks = character.bones.map((bone, j) => {
    const values = new Float32Array(frames.length * 4);
    frames.forEach((f, i) => values.set([f[j * 4 + 1], f[j * 4 + 2], f[j * 4 + 3], f[j * 4]], i * 4));
    return new THREE.QuaternionKeyframeTrack(`${bone.name}.quaternion`, times, values);
  });
  return new THREE.AnimationClip('qpgesture', frames.length / fps, tracks);
}

export async function downloadGlb(session) {
  const character = new Character(session.header);
  const clip = clipOf(session, character);
  const glb = await new GLTFExporter().parseAsync(character.root, { binary: true, animations: [clip] });
  save(new Blob([glb], { type: 'model/gltf-binary' }), `qpgesture-${stamp()}.glb`);
}
