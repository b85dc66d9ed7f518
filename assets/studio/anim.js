// The animation as the browser plays it: a .glb input through three.js's
// GLTFLoader and its clips, or any other input (FBX, BVH, a mesh sequence)
// as frames the library posed (one GLB node per frame, their times given),
// shown one at a time. Both have a timeline with play/pause/scrub, the
// times the current settings sample marked on it, and the copies' poses as
// ghosts. For tests #anim's data-frames is the frames loaded (0 for a .glb).
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import * as SkeletonUtils from 'three/addons/utils/SkeletonUtils.js';
import { Stage } from './view.js';

const MAX_GHOSTS = 24;
const GHOST = () => new THREE.MeshBasicMaterial({ color: 0x88bbff, transparent: true, opacity: 0.18, depthWrite: false });

export class Player extends Stage {
  constructor(el, ui) {
    super(el, { background: 0x24262a, near: 0.01, far: 1000 });
    this.ui = ui; // { clip, play, time, marks, label }
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x444455, 2.4));
    this.model = null;
    this.ghosts = [];
    this.times = [];
    this.frames = null; // { meshes, times } when playing posed frames
    this.start = 0;
    this.end = 0;
    this.playing = false;
    this.reload = null; // set by the page: fetches clip k's frames
    ui.play.onclick = () => this.toggle();
    ui.time.oninput = () => this.seek(+ui.time.value);
    ui.clip.onchange = () => (this.frames ? this.reload && this.reload(+ui.clip.value) : this.choose(+ui.clip.value));
    this.resize();
  }

  async show(buffer) {
    const gltf = await new GLTFLoader().parseAsync(buffer, '');
    if (this.model) this.scene.remove(this.model);
    this.model = gltf.scene;
    this.scene.add(this.model);
    const box = new THREE.Box3().setFromObject(this.model);
    const r = box.getSize(new THREE.Vector3()).length() || 1;
    this.controls.target.copy(box.getCenter(new THREE.Vector3()));
    this.camera.position.copy(this.controls.target).add(new THREE.Vector3(0.9 * r, 0.5 * r, 1.3 * r));
    this.controls.update();
    return gltf;
  }

  // A .glb input, played by three.js.
  async load(buffer) {
    this.gltf = await this.show(buffer);
    this.frames = null;
    this.el.dataset.frames = 0;
    this.ui.clip.replaceChildren(...this.gltf.animations.map((a, k) => new Option(a.name || `clip ${k}`, k)));
    this.choose(0);
  }

  // The input's clips (from the library's summary), for the frames' choice.
  setClips(clips) { this.clips = clips || []; }

  // Frames the library posed: the GLB's meshes in order, at `times`.
  async loadFrames(buffer, times, clip) {
    const gltf = await this.show(buffer);
    const meshes = [];
    gltf.scene.traverse((o) => { if (o.isMesh) meshes.push(o); });
    this.frames = { meshes, times };
    this.el.dataset.frames = meshes.length;
    this.clip = null;
    this.mixer = null;
    this.ui.clip.replaceChildren(...(this.clips || []).map((c, k) => new Option(c.name || `clip ${k}`, k)));
    this.ui.clip.value = clip;
    this.setRange(times[0] || 0, times[times.length - 1] || 0);
  }

  choose(k) {
    this.clip = this.gltf.animations[k] || null;
    this.mixer = new THREE.AnimationMixer(this.model);
    if (this.clip) this.mixer.clipAction(this.clip).play();
    this.setRange(0, this.clip ? this.clip.duration : 0);
  }

  setRange(start, end) {
    this.start = start;
    this.end = end;
    this.ui.time.min = start;
    this.ui.time.max = end;
    this.setMarks(this.times);
    this.seek(start);
  }

  // The frame nearest time `t`.
  nearest(t) {
    const { times } = this.frames;
    let best = 0;
    for (let k = 1; k < times.length; k++) if (Math.abs(times[k] - t) < Math.abs(times[best] - t)) best = k;
    return best;
  }

  seek(t) {
    this.t = t;
    if (this.mixer) this.mixer.setTime(t);
    if (this.frames) {
      const k = this.nearest(t);
      this.frames.meshes.forEach((m, i) => { m.visible = i === k; });
    }
    this.ui.time.value = t;
    this.ui.label.textContent = `${t.toFixed(2)} s`;
    this.render();
  }

  toggle() {
    this.playing = !this.playing;
    this.ui.play.textContent = this.playing ? 'pause' : 'play';
    let last = performance.now();
    const step = (now) => {
      const d = this.end - this.start;
      if (!this.playing || !(d > 0)) return;
      this.seek(this.start + ((((this.t || 0) - this.start) + (now - last) / 1000) % d));
      last = now;
      requestAnimationFrame(step);
    };
    requestAnimationFrame(step);
  }

  // A ghost of the pose at time `t`.
  ghost(t) {
    if (this.frames) {
      const mesh = this.frames.meshes[this.nearest(t)];
      const g = new THREE.Mesh(mesh.geometry, GHOST());
      mesh.updateWorldMatrix(true, false);
      g.applyMatrix4(mesh.matrixWorld);
      return g;
    }
    const g = SkeletonUtils.clone(this.model);
    g.traverse((o) => { if (o.isMesh) o.material = GHOST(); });
    const mixer = new THREE.AnimationMixer(g);
    mixer.clipAction(this.clip).play();
    mixer.setTime(t);
    return g;
  }

  // Marks the sample times on the timeline and poses a ghost at each.
  setMarks(times) {
    this.times = times || [];
    const d = this.end - this.start;
    this.ui.marks.replaceChildren(...this.times.filter(() => d > 0).map((t) => {
      const m = document.createElement('span');
      m.style.left = `${(100 * (t - this.start)) / d}%`;
      m.title = `${t.toFixed(3)} s`;
      return m;
    }));
    this.ui.marks.dataset.count = this.ui.marks.children.length;
    for (const g of this.ghosts) this.scene.remove(g);
    this.ghosts = [];
    if (!(this.clip || this.frames) || !this.model) return this.render();
    for (const t of this.times.slice(0, MAX_GHOSTS)) {
      const g = this.ghost(t);
      this.scene.add(g);
      this.ghosts.push(g);
    }
    this.render();
  }
}
