// The 3D view: the sculpture's GLB (glTF's metres and +Y up, shown in
// millimetres) on a build plate, with the `bed` box (X x Y x Z, Z up) when
// one is set; orbit and zoom.
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';

// Bodies of a mesh: triangles joined through shared vertex positions.
export function countComponents(geometry) {
  const pos = geometry.getAttribute('position');
  const ids = new Map();
  const vertex = new Uint32Array(pos.count);
  for (let i = 0; i < pos.count; i++) {
    const key = `${pos.getX(i)},${pos.getY(i)},${pos.getZ(i)}`;
    let id = ids.get(key);
    if (id === undefined) { id = ids.size; ids.set(key, id); }
    vertex[i] = id;
  }
  const parent = new Uint32Array(ids.size).map((_, i) => i);
  const find = (x) => { while (parent[x] !== x) { parent[x] = parent[parent[x]]; x = parent[x]; } return x; };
  const index = geometry.index ? geometry.index.array : null;
  const n = index ? index.length : pos.count;
  const used = new Uint8Array(ids.size);
  for (let t = 0; t + 2 < n; t += 3) {
    const a = vertex[index ? index[t] : t], b = vertex[index ? index[t + 1] : t + 1], c = vertex[index ? index[t + 2] : t + 2];
    used[a] = used[b] = used[c] = 1;
    parent[find(a)] = find(b);
    parent[find(b)] = find(c);
  }
  let count = 0;
  for (let i = 0; i < ids.size; i++) if (used[i] && find(i) === i) count++;
  return { components: count, triangles: Math.floor(n / 3) };
}

// A three.js view in `el`: renderer, scene, camera with orbit controls,
// kept to the element's size; the sculpture's view and the animation's
// player both are one.
export class Stage {
  constructor(el, { background, near, far, pixelRatio }) {
    this.el = el;
    this.renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
    if (pixelRatio) this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    el.append(this.renderer.domElement);
    this.scene = new THREE.Scene();
    this.scene.background = new THREE.Color(background);
    this.camera = new THREE.PerspectiveCamera(40, 1, near, far);
    this.controls = new OrbitControls(this.camera, this.renderer.domElement);
    this.controls.addEventListener('change', () => this.render());
    new ResizeObserver(() => this.resize()).observe(el);
  }

  resize() {
    const w = Math.max(1, this.el.clientWidth), h = Math.max(1, this.el.clientHeight);
    this.renderer.setSize(w, h, false);
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  render() { this.renderer.render(this.scene, this.camera); }
}

export class View extends Stage {
  constructor(el) {
    super(el, { background: 0x2a2c30, near: 1, far: 20000, pixelRatio: true });
    this.camera.position.set(180, 160, 220);
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x444455, 2.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(1, 2, 1.5);
    this.scene.add(sun);
    // The GLB's metres as the print's millimetres.
    this.frame = new THREE.Group();
    this.frame.scale.setScalar(1000);
    this.scene.add(this.frame);
    this.plate = null;
    this.model = null;
    this.resize();
  }

  // Shows the GLB in `buffer`; `bed` is the recipe's XxYxZ text, if any.
  async show(buffer, bed) {
    const gltf = await new GLTFLoader().parseAsync(buffer, '');
    let mesh = null;
    gltf.scene.traverse((o) => { if (o.isMesh && !mesh) mesh = o; });
    if (!mesh) throw new Error('the preview holds no mesh');
    const geometry = mesh.geometry;
    const coloured = !!geometry.getAttribute('color');
    const material = new THREE.MeshStandardMaterial({ color: coloured ? 0xffffff : 0xd8d2c4, vertexColors: coloured, roughness: 0.75, metalness: 0 });
    if (this.model) { this.frame.remove(this.model); this.model.geometry.dispose(); }
    this.model = new THREE.Mesh(geometry, material);
    this.frame.add(this.model);
    this.frame.updateMatrixWorld(true);
    const box = new THREE.Box3().setFromObject(this.model);
    this.placePlate(box, bed);
    this.fit(box);
    this.render();
    return { ...countComponents(geometry), coloured };
  }

  // Marks `points` (print mm, +Z up) in `colour` over the sculpture, in
  // the GLB's frame (x, z, -y) / 1000, as the overlay `name` (one of each
  // name: 'thin' for the check's thin walls, 'thickened' for what
  // thickening changed). Returns how many it drew.
  showPoints(name, points, colour) {
    this.overlays = this.overlays || {};
    const old = this.overlays[name];
    if (old) { this.frame.remove(old); old.geometry.dispose(); delete this.overlays[name]; }
    if (!points || points.length === 0) { this.render(); return 0; }
    const xyz = new Float32Array(points.length * 3);
    points.forEach((p, i) => { xyz[3 * i] = p[0] / 1000; xyz[3 * i + 1] = p[2] / 1000; xyz[3 * i + 2] = -p[1] / 1000; });
    const geometry = new THREE.BufferGeometry();
    geometry.setAttribute('position', new THREE.BufferAttribute(xyz, 3));
    const material = new THREE.PointsMaterial({ color: colour, size: 4, sizeAttenuation: false, depthTest: false });
    const dots = new THREE.Points(geometry, material);
    dots.renderOrder = 1;
    this.frame.add(dots);
    this.overlays[name] = dots;
    this.render();
    return points.length;
  }

  placePlate(box, bed) {
    if (this.plate) this.scene.remove(this.plate);
    this.plate = new THREE.Group();
    const c = box.getCenter(new THREE.Vector3());
    const m = /^\s*([\d.]+)\s*x\s*([\d.]+)\s*x\s*([\d.]+)\s*$/i.exec(bed || '');
    const size = box.getSize(new THREE.Vector3());
    const side = m ? Math.max(+m[1], +m[2]) : Math.max(200, 1.5 * Math.max(size.x, size.z));
    const grid = new THREE.GridHelper(side, 20, 0x667788, 0x3c4148);
    grid.position.set(c.x, box.min.y, c.z);
    this.plate.add(grid);
    if (m) {
      const bedBox = new THREE.BoxGeometry(+m[1], +m[3], +m[2]);
      const lines = new THREE.LineSegments(new THREE.EdgesGeometry(bedBox), new THREE.LineBasicMaterial({ color: 0x88aacc }));
      lines.position.set(c.x, box.min.y + +m[3] / 2, c.z);
      this.plate.add(lines);
    }
    this.scene.add(this.plate);
  }

  fit(box) {
    const centre = box.getCenter(new THREE.Vector3());
    const r = box.getSize(new THREE.Vector3()).length() / 2 || 50;
    const dir = this.camera.position.clone().sub(this.controls.target).normalize();
    this.controls.target.copy(centre);
    this.camera.position.copy(this.controls.target).addScaledVector(dir, 3.2 * r);
    this.controls.update();
  }
}
