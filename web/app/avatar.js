// A character the user drops in: a VRM (through three-vrm, driven by the server's `vrm` target:
// normalised humanoid bones by VRM name) or a GLB (its nodes driven by name from the target the
// server retargets to).
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import { VRMLoaderPlugin, VRMUtils } from '@pixiv/three-vrm';

const HAND_NAMES = ['rightHand', 'leftHand'];

export class Avatar {
  /** Loads a .vrm or .glb from its bytes; throws an Error that says what is wrong. */
  static async load(fileName, bytes) {
    const loader = new GLTFLoader();
    loader.register((parser) => new VRMLoaderPlugin(parser));
    let gltf;
    try {
      gltf = await loader.parseAsync(bytes, '');
    } catch (e) {
      throw new Error(`${fileName} is not a glTF binary three.js can read: ${e.message ?? e}`);
    }
    const vrm = gltf.userData.vrm ?? null;
    if (/\.vrm$/i.test(fileName) && !vrm) throw new Error(`${fileName} has no VRM extension (VRMC_vrm or VRM)`);
    return new Avatar(fileName, gltf, vrm);
  }

  constructor(fileName, gltf, vrm) {
    this.fileName = fileName;
    this.vrm = vrm;
    this.root = vrm ? vrm.scene : gltf.scene;
    if (vrm) {
      VRMUtils.removeUnnecessaryVertices?.(vrm.scene);
      VRMUtils.rotateVRM0?.(vrm);
    }
    this.root.traverse((o) => {
      if (o.isMesh) {
        o.castShadow = true;
        o.receiveShadow = true;
        o.frustumCulled = false;
      }
    });
    this.nodes = new Map();
    this.root.traverse((o) => {
      if (o.name && !this.nodes.has(o.name)) this.nodes.set(o.name, o);
    });
    this.joints = [];
  }

  /** The retarget target the server is asked for: `vrm` for a VRM; for a GLB, by its bone
   * names, `mixamo` (mixamorig:*) or `ue5` (pelvis, spine_01, …), else a custom rig the server
   * was started with (`--rig NAME=FILE`) named as the file (`targets` from GET /v1/info). */
  targetFor(targets = []) {
    if (this.vrm) return 'vrm';
    const has = (name) => this.nodes.has(THREE.PropertyBinding.sanitizeNodeName(name));
    if (has('mixamorig:Hips')) return 'mixamo';
    if (has('pelvis') && has('spine_01')) return 'ue5';
    const stem = this.fileName.replace(/\.[^.]*$/, '');
    if (targets.includes(stem)) return stem;
    throw new Error(`its bones are neither Mixamo's nor UE5's, and the server has no rig named "${stem}" (start it with --rig ${stem}=${this.fileName})`);
  }

  /** Maps the stream's joints (its header) onto this avatar's bones; returns how many matched. */
  bind(header) {
    this.joints = header.joints.map((j) => {
      if (this.vrm) return this.vrm.humanoid.getNormalizedBoneNode(j.name) ?? null;
      return this.nodes.get(THREE.PropertyBinding.sanitizeNodeName(j.name)) ?? null;
    });
    const bound = this.joints.filter(Boolean).length;
    if (!bound) throw new Error(`none of the stream's ${header.joints.length} joints (${header.joints.slice(0, 4).map((j) => j.name).join(', ')}, …) is a bone of ${this.fileName}`);
    return bound;
  }

  apply(frame) {
    this.joints.forEach((node, i) => {
      if (node) node.quaternion.set(frame[i * 4 + 1], frame[i * 4 + 2], frame[i * 4 + 3], frame[i * 4]).normalize();
    });
  }

  update(seconds) {
    this.vrm?.update(seconds);
  }

  /** World positions of the hands' raw bones (VRM names; for a GLB, nodes named so). */
  positions(names = HAND_NAMES) {
    this.root.updateMatrixWorld(true);
    return Object.fromEntries(names.map((n) => {
      const node = this.vrm ? this.vrm.humanoid.getRawBoneNode(n) : this.nodes.get(n);
      return [n, node ? node.getWorldPosition(new THREE.Vector3()).toArray() : null];
    }));
  }

  dispose() {
    if (this.vrm) VRMUtils.deepDispose(this.root);
  }
}
