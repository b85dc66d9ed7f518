// The animation as the browser plays it (a .glb input, through three.js's
// GLTFLoader): its clips, a timeline with play/pause/scrub, the times the
// current settings sample marked on it, and the copies' poses as ghosts.
import * as THREE from 'three';
import { GLTFLoader } from 'three/addons/loaders/GLTFLoader.js';
import * as SkeletonUtils from 'three/addons/utils/SkeletonUtils.js';
import { Stage } from './view.js';

const MAX_GHOSTS = 24;

export class Player extends Stage {
  constructor(el, ui) {
    super(el, { background: 0x24262a, near: 0.01, far: 1000 });
    this.ui = ui; // { clip, play, time, marks, label }
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x444455, 2.4));
    this.model = null;
    this.ghosts = [];
    this.times = [];
    this.playing = false;
    ui.play.onclick = () => this.toggle();
    ui.time.oninput = () => this.seek(+ui.time.value);
    ui.clip.onchange = () => this.choose(+ui.clip.value);
    this.resize();
  }

  async load(buffer) {
    this.gltf = await new GLTFLoader().parseAsync(buffer, '');
    if (this.model) this.scene.remove(this.model);
    this.model = this.gltf.scene;
    this.scene.add(this.model);
    this.ui.clip.replaceChildren(...this.gltf.animations.map((a, k) => new Option(a.name || `clip ${k}`, k)));
    const box = new THREE.Box3().setFromObject(this.model);
    const r = box.getSize(new THREE.Vector3()).length() || 1;
    this.controls.target.copy(box.getCenter(new THREE.Vector3()));
    this.camera.position.copy(this.controls.target).add(new THREE.Vector3(0.9 * r, 0.5 * r, 1.3 * r));
    this.controls.update();
    this.choose(0);
  }

  choose(k) {
    this.clip = this.gltf.animations[k] || null;
    this.mixer = new THREE.AnimationMixer(this.model);
    if (this.clip) this.mixer.clipAction(this.clip).play();
    this.ui.time.max = this.clip ? this.clip.duration : 0;
    this.setMarks(this.times);
    this.seek(0);
  }

  seek(t) {
    this.t = t;
    if (this.mixer) this.mixer.setTime(t);
    this.ui.time.value = t;
    this.ui.label.textContent = `${t.toFixed(2)} s`;
    this.render();
  }

  toggle() {
    this.playing = !this.playing;
    this.ui.play.textContent = this.playing ? 'pause' : 'play';
    let last = performance.now();
    const step = (now) => {
      if (!this.playing || !this.clip) return;
      this.seek(((this.t || 0) + (now - last) / 1000) % this.clip.duration);
      last = now;
      requestAnimationFrame(step);
    };
    requestAnimationFrame(step);
  }

  // Marks the sample times on the timeline and poses a ghost at each.
  setMarks(times) {
    this.times = times || [];
    const d = this.clip ? this.clip.duration : 0;
    this.ui.marks.replaceChildren(...this.times.filter(() => d > 0).map((t) => {
      const m = document.createElement('span');
      m.style.left = `${(100 * t) / d}%`;
      m.title = `${t.toFixed(3)} s`;
      return m;
    }));
    this.ui.marks.dataset.count = this.ui.marks.children.length;
    for (const g of this.ghosts) this.scene.remove(g);
    this.ghosts = [];
    if (!this.clip || !this.model) return this.render();
    for (const t of this.times.slice(0, MAX_GHOSTS)) {
      const ghost = SkeletonUtils.clone(this.model);
      ghost.traverse((o) => {
        if (o.isMesh) o.material = new THREE.MeshBasicMaterial({ color: 0x88bbff, transparent: true, opacity: 0.18, depthWrite: false });
      });
      const mixer = new THREE.AnimationMixer(ghost);
      mixer.clipAction(this.clip).play();
      mixer.setTime(t);
      this.scene.add(ghost);
      this.ghosts.push(ghost);
    }
    this.render();
  }
}
