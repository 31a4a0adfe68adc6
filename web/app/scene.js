// The 3D stage: renderer, camera with orbit controls, lights with soft shadows, a floor.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';

export function createStage(container) {
  const renderer = new THREE.WebGLRenderer({ antialias: true });
  const maxRatio = Math.min(window.devicePixelRatio, 2);
  renderer.setPixelRatio(maxRatio);
  renderer.outputColorSpace = THREE.SRGBColorSpace;
  renderer.toneMapping = THREE.ACESFilmicToneMapping;
  renderer.toneMappingExposure = 1.05;
  renderer.shadowMap.enabled = true;
  renderer.shadowMap.type = THREE.PCFShadowMap;
  container.prepend(renderer.domElement);

  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0x1a2033);
  scene.fog = new THREE.Fog(0x1a2033, 6, 16);

  const camera = new THREE.PerspectiveCamera(32, 1, 0.05, 50);
  camera.position.set(0.85, 1.5, 3.5);
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.target.set(0, 1.18, 0);
  controls.enableDamping = true;
  controls.minDistance = 0.8;
  controls.maxDistance = 9;
  controls.maxPolarAngle = Math.PI * 0.95;

  scene.add(new THREE.HemisphereLight(0xdfe8ff, 0x2a2230, 1.1));
  const key = new THREE.DirectionalLight(0xfff1e0, 2.4);
  key.position.set(2.2, 4.0, 3.0);
  key.castShadow = true;
  key.shadow.mapSize.set(1024, 1024);
  key.shadow.camera.left = -2;
  key.shadow.camera.right = 2;
  key.shadow.camera.top = 3;
  key.shadow.camera.bottom = -1;
  key.shadow.bias = -0.0005;
  key.shadow.radius = 4;
  scene.add(key);
  const rim = new THREE.DirectionalLight(0x8fb4ff, 1.3);
  rim.position.set(-3, 2.5, -2.5);
  scene.add(rim);

  const floor = new THREE.Mesh(
    new THREE.CircleGeometry(6, 96),
    new THREE.MeshStandardMaterial({ color: 0x262d44, roughness: 0.92, metalness: 0 }),
  );
  floor.rotation.x = -Math.PI / 2;
  floor.receiveShadow = true;
  scene.add(floor);
  const rings = new THREE.PolarGridHelper(3, 8, 6, 64, 0x3a4466, 0x2e3654);
  rings.position.y = 0.002;
  scene.add(rings);

  const resize = () => {
    const { clientWidth: w, clientHeight: h } = container;
    if (!w || !h) return;
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  };
  new ResizeObserver(resize).observe(container);
  resize();

  /**
   * Runs `update(seconds)` and renders, at most 60 times a second and never more than half the
   * time: where rendering is slow (software WebGL), the page's thread stays free for the stream's
   * messages and the audio it sends, which would otherwise queue behind the frames.
   */
  const stats = { renderMs: 0 };
  const run = (update) => {
    const timer = new THREE.Timer();
    let next = 0;
    let cost = 0;
    renderer.setAnimationLoop((time) => {
      if (time < next) return;
      const started = performance.now();
      timer.update(time);
      update(timer.getDelta());
      controls.update();
      renderer.render(scene, camera);
      cost = 0.8 * cost + 0.2 * (performance.now() - started);
      stats.renderMs = cost;
      next = time + Math.max(16, 2 * cost) - 2;
      // Slower than 50 ms a frame: fewer pixels (down to a quarter), until it is fast again.
      const ratio = renderer.getPixelRatio();
      if (cost > 50 && ratio > 0.5) renderer.setPixelRatio(Math.max(0.5, ratio * 0.75));
      else if (cost < 25 && ratio < maxRatio) renderer.setPixelRatio(Math.min(maxRatio, ratio / 0.75));
    });
  };
  return { renderer, scene, camera, controls, run, stats };
}
