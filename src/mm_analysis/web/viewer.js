// The 3D page of a run (mm_analysis.view writes the data, esbuild bundles this with three.js
// and urdf-loader into one script inlined into view.html). The run's data is the JSON in
// <script id="run-data">: the URDF, per frame the time, the base pose and the joint positions,
// and the paths (the base's, its reference, the tool's and its target) in the odom frame.
import * as THREE from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { STLLoader } from 'three/examples/jsm/loaders/STLLoader.js';
import URDFLoader from 'urdf-loader';

const data = JSON.parse(document.getElementById('run-data').textContent);
const status = document.getElementById('status');
const slider = document.getElementById('time');
const play = document.getElementById('play');

const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
renderer.setPixelRatio(window.devicePixelRatio);
document.getElementById('view').appendChild(renderer.domElement);
const scene = new THREE.Scene();
scene.background = new THREE.Color(0xf2f2f2);
const camera = new THREE.PerspectiveCamera(45, 1, 0.01, 200);
const controls = new OrbitControls(camera, renderer.domElement);
scene.add(new THREE.HemisphereLight(0xffffff, 0x888888, 2.0));
const sun = new THREE.DirectionalLight(0xffffff, 1.5);
sun.position.set(3, 5, 4);
scene.add(sun);

// ROS is z-up, three.js y-up: the world (odom) is one group turned onto three's axes.
const world = new THREE.Group();
world.rotation.x = -Math.PI / 2;
scene.add(world);
const grid = new THREE.GridHelper(10, 20, 0x999999, 0xcccccc);
grid.rotation.x = Math.PI / 2;
world.add(grid);

function line(points, color) {
  if (!points || points.length < 2) return;
  const geometry = new THREE.BufferGeometry().setFromPoints(
    points.map((p) => new THREE.Vector3(p[0], p[1], p[2] ?? 0.0)));
  world.add(new THREE.Line(geometry, new THREE.LineBasicMaterial({ color })));
}
line(data.paths.reference, 0x1a99ff);
line(data.paths.base, 0x333333);
line(data.paths.tool_target, 0xff8000);
line(data.paths.tool, 0x33cc33);

const meshes = data.meshes || {};
const loader = new URDFLoader();
loader.loadMeshCb = (path, manager, done) => {
  const mesh = meshes[path];
  const material = new THREE.MeshStandardMaterial({ color: 0xaaaaaa });
  if (mesh && mesh.format === 'stl') {
    const bytes = Uint8Array.from(atob(mesh.base64), (c) => c.charCodeAt(0));
    done(new THREE.Mesh(new STLLoader().parse(bytes.buffer), material));
    return;
  }
  // not found where the URDF said (a package:// path): a small box marks the link
  done(new THREE.Mesh(new THREE.BoxGeometry(0.05, 0.05, 0.05), material));
};
const robot = loader.parse(data.urdf);
world.add(robot);

// A link drawn by nothing (a URDF with inertias only): a rod from its frame to each child
// joint, so the arm is seen moving.
const rod = new THREE.MeshStandardMaterial({ color: 0xe8a040 });
Object.values(robot.joints).forEach((joint) => {
  const link = joint.parent;
  if (!link || link.children.some((c) => c.isURDFVisual)) return;
  const length = joint.position.length();
  if (length < 1e-3) return;
  const mesh = new THREE.Mesh(new THREE.CylinderGeometry(0.03, 0.03, length, 16), rod);
  mesh.position.copy(joint.position).multiplyScalar(0.5);
  mesh.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0),
    joint.position.clone().normalize());
  link.add(mesh);
});

const frames = data.frames;
const t0 = frames[0].t;
const t1 = frames[frames.length - 1].t;
slider.min = t0;
slider.max = t1;
slider.step = 'any';

function frameAt(t) {
  let lo = 0;
  let hi = frames.length - 1;
  while (lo < hi) {
    const mid = (lo + hi + 1) >> 1;
    if (frames[mid].t <= t) lo = mid; else hi = mid - 1;
  }
  return frames[lo];
}

let current = t0;
function show(t) {
  current = Math.min(Math.max(t, t0), t1);
  const f = frameAt(current);
  robot.position.set(f.p[0], f.p[1], f.p[2]);
  robot.quaternion.set(f.q[0], f.q[1], f.q[2], f.q[3]);
  data.joints.forEach((name, i) => robot.setJointValue(name, f.j[i]));
  slider.value = current;
  status.textContent = `t = ${current.toFixed(3)} s of ${t1.toFixed(3)} s`;
  window.viewer = { ready: true, t: current, frame: f };
}

function resize() {
  const view = document.getElementById('view');
  renderer.setSize(view.clientWidth, view.clientHeight);
  camera.aspect = view.clientWidth / Math.max(1, view.clientHeight);
  camera.updateProjectionMatrix();
}
window.addEventListener('resize', resize);

// the camera looks at the middle of the base's path from above and behind
const xs = data.paths.base.map((p) => p[0]);
const ys = data.paths.base.map((p) => p[1]);
const cx = (Math.min(...xs) + Math.max(...xs)) / 2;
const cy = (Math.min(...ys) + Math.max(...ys)) / 2;
const span = Math.max(2.0, Math.max(...xs) - Math.min(...xs), Math.max(...ys) - Math.min(...ys));
controls.target.set(cx, 0.5, -cy);
camera.position.set(cx - 0.8 * span, 1.4 * span, -cy + 1.3 * span);
controls.update();

let playing = false;
let wall0 = 0;
let sim0 = 0;
function toggle(on) {
  playing = on;
  play.textContent = on ? 'pause' : 'play';
  wall0 = performance.now();
  sim0 = current >= t1 ? t0 : current;
}
play.addEventListener('click', () => toggle(!playing));
slider.addEventListener('input', () => { toggle(false); show(parseFloat(slider.value)); });

function animate() {
  if (playing) {
    show(sim0 + (performance.now() - wall0) / 1000.0);
    if (current >= t1) toggle(false);
  }
  controls.update();
  renderer.render(scene, camera);
  requestAnimationFrame(animate);
}

window.addEventListener('error', (e) => console.error(`viewer: ${e.message}`));
const hash = /t=([0-9.eE+-]+)/.exec(window.location.hash);
resize();
show(hash ? parseFloat(hash[1]) : t0);
if (!hash) toggle(true);
animate();
console.log(`viewer: ready, ${frames.length} frames, ${data.joints.length} joints`);
