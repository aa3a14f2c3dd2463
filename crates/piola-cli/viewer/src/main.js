// The page of `piola view` (docs/viewer.md): the scene description from
// /api/scene, frames from /api/frame/K (little-endian f64: time, each
// body's drawn node positions, each rigid body's centre and rotation),
// cell fields from /api/field/K/NAME (f32 per element), the live commands
// POSTed to /api/live/COMMAND.

import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { ColourMap, label, range } from './colour.js';
import { Plot } from './plot.js';

const $ = (id) => document.getElementById(id);
const CACHE = 64; // frames (and fields) kept in memory, the oldest dropped first
const PREFETCH = 8; // frames fetched ahead while playing
const COLOUR_STEPS = 256; // colours of the map a value is rounded to
const POLL_MS = 250; // live mode: how often the frame count is refreshed
const RANGE_MS = 2000; // live mode: how often the colour range is refreshed

async function get(path, kind) {
  const response = await fetch(path);
  if (!response.ok) throw new Error(`${path}: ${response.status} ${await response.text()}`);
  return kind === 'json' ? response.json() : kind === 'text' ? response.text() : response.arrayBuffer();
}

async function post(command, body) {
  const response = await fetch(`/api/live/${command}`, {
    method: 'POST',
    headers: { 'Content-Type': 'application/json' },
    body: body === undefined ? '' : JSON.stringify(body),
  });
  if (!response.ok) throw new Error(`${command}: ${await response.text()}`);
  return response.json();
}

// Replaces an object's points (setFromPoints cannot grow an existing attribute).
function setPoints(object, points) {
  object.geometry.dispose();
  object.geometry = new THREE.BufferGeometry().setFromPoints(points);
}

function showError(e) {
  console.error(e);
  $('message').textContent = String(e.message || e);
}

// The value of `key` in `cache`, made by `make` (a promise) the first time.
function cached(cache, key, make) {
  if (!cache.has(key)) {
    const promise = make();
    cache.set(key, promise);
    promise.catch(() => cache.delete(key));
    if (cache.size > CACHE) cache.delete(cache.keys().next().value);
  }
  return cache.get(key);
}

// A frame's bytes split into time, per-body positions and rigid poses.
function parseFrame(scene, buffer) {
  const a = new Float64Array(buffer);
  let at = 1;
  const bodies = scene.bodies.map((b) => {
    const p = a.subarray(at, at + 3 * b.nodes.length);
    at += 3 * b.nodes.length;
    return p;
  });
  const poses = scene.rigid.map(() => {
    const p = a.subarray(at, at + 12);
    at += 12;
    const m = new THREE.Matrix4();
    m.set(p[3], p[4], p[5], p[0], p[6], p[7], p[8], p[1], p[9], p[10], p[11], p[2], 0, 0, 0, 1);
    return m;
  });
  return { time: a[0], bodies, poses, bytes: buffer };
}

class Viewer {
  constructor(scene) {
    this.scene = scene;
    this.colours = new ColourMap(scene.colour_map);
    // The colour map sampled at COLOUR_STEPS points, linear RGB.
    this.table = new Float32Array(3 * COLOUR_STEPS);
    for (let i = 0; i < COLOUR_STEPS; i++) this.table.set(this.colours.linearAt(i / (COLOUR_STEPS - 1)), 3 * i);
    this.frames = new Map();
    this.fields = new Map();
    this.frameCount = 1;
    this.firstFrame = 0; // live: the oldest frame the history keeps
    this.current = -1;
    this.playing = false;
    this.field = 'von_mises';
    this.range = [0, 0]; // the field's range over a sample of the frames
    this.drawn = []; // [mesh, vertex positions] of every drawn body
    this.build();
  }

  build() {
    const s = this.scene;
    const canvas = $('canvas');
    this.renderer = new THREE.WebGLRenderer({ canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(window.devicePixelRatio || 1);
    this.world = new THREE.Scene();
    this.world.background = new THREE.Color(0xf4f4f4);
    const up = new THREE.Vector3(...s.up);
    this.up = up;
    const [low, high] = s.bounds.map((b) => new THREE.Vector3(...b));
    const centre = low.clone().add(high).multiplyScalar(0.5);
    const extent = Math.max(high.clone().sub(low).length(), 1e-3);
    this.extent = extent;
    this.camera = new THREE.PerspectiveCamera(35, 1, extent / 1000, extent * 100);
    this.camera.up.copy(up);
    // Looking at the bodies from the side and above, framed on their bounds.
    const side = Math.abs(up.z) > 0.9 ? new THREE.Vector3(1, -1.6, 0) : new THREE.Vector3(1, 0, 1.6);
    const offset = s.dimension === 2 ? new THREE.Vector3(0, 0, 1) : side.normalize().addScaledVector(up, 0.45).normalize();
    this.camera.position.copy(centre).addScaledVector(offset, 1.4 * extent);
    this.controls = new OrbitControls(this.camera, canvas);
    this.controls.target.copy(centre);
    this.controls.update();
    this.world.add(new THREE.HemisphereLight(0xffffff, 0x808080, 1.2));
    const sun = new THREE.DirectionalLight(0xffffff, 1.3);
    sun.position.copy(offset).addScaledVector(up, 1).multiplyScalar(10 * extent);
    this.world.add(sun);
    this.world.add(this.ground(low, centre, up, extent));

    this.bodyMeshes = s.bodies.map((b) => {
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(3 * b.triangles.length), 3));
      geometry.setAttribute('color', new THREE.BufferAttribute(new Float32Array(3 * b.triangles.length), 3));
      geometry.setAttribute('normal', new THREE.BufferAttribute(new Float32Array(3 * b.triangles.length), 3));
      const material = new THREE.MeshLambertMaterial({ vertexColors: true, side: THREE.DoubleSide });
      const mesh = new THREE.Mesh(geometry, material);
      mesh.frustumCulled = false;
      this.world.add(mesh);
      return mesh;
    });
    this.rigidMeshes = s.rigid.map((r) => {
      if (r.triangles.length === 0 || (r.unbounded && s.dimension === 3)) return null;
      const geometry = new THREE.BufferGeometry();
      geometry.setAttribute('position', new THREE.BufferAttribute(new Float32Array(r.vertices), 3));
      geometry.setIndex(r.triangles);
      geometry.computeVertexNormals();
      const colour = r.motion === 'static' ? 0xb0b0b0 : 0x9a9a9a;
      const mesh = new THREE.Mesh(geometry, new THREE.MeshLambertMaterial({ color: colour, flatShading: true, side: THREE.DoubleSide }));
      mesh.matrixAutoUpdate = false;
      this.world.add(mesh);
      return mesh;
    });
    this.axes = s.rigid.map((r) => {
      const axes = new THREE.AxesHelper(0.08 * extent);
      axes.matrixAutoUpdate = false;
      axes.visible = false;
      this.world.add(axes);
      return r.motion === 'static' ? null : axes;
    });
    this.joints = new THREE.LineSegments(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0xff7f0e }));
    this.jointPoints = new THREE.Points(new THREE.BufferGeometry(), new THREE.PointsMaterial({ color: 0xff7f0e, size: 0.02 * extent }));
    this.contacts = new THREE.LineSegments(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0xd62728 }));
    this.contactPoints = new THREE.Points(new THREE.BufferGeometry(), new THREE.PointsMaterial({ color: 0xd62728, size: 0.015 * extent }));
    this.spring = new THREE.Line(new THREE.BufferGeometry(), new THREE.LineBasicMaterial({ color: 0x2ca02c }));
    for (const o of [this.joints, this.jointPoints, this.contacts, this.contactPoints, this.spring]) {
      o.frustumCulled = false;
      this.world.add(o);
    }
    this.resize();
    new ResizeObserver(() => this.resize()).observe($('view'));
  }

  // A grid on the ground, under the bodies' centre at the height of their lowest point.
  ground(low, centre, up, extent) {
    // 24 cells of a round size (1, 2 or 5 times a power of ten) near an
    // eighth of the bodies' size: a grid about three times their size.
    const rough = extent / 8;
    const power = Math.pow(10, Math.floor(Math.log10(rough)));
    const spacing = power * [1, 2, 5, 10].find((m) => m * power >= rough);
    const grid = new THREE.GridHelper(24 * spacing, 24, 0x999999, 0xd0d0d0);
    if (this.scene.dimension === 2) {
      // The plane of the drawing, just behind it.
      grid.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), new THREE.Vector3(0, 0, 1));
      grid.position.set(centre.x, centre.y, -1e-3 * extent);
    } else {
      grid.quaternion.setFromUnitVectors(new THREE.Vector3(0, 1, 0), up);
      grid.position.copy(centre).addScaledVector(up, low.dot(up) - centre.dot(up));
    }
    return grid;
  }

  resize() {
    const view = $('view');
    this.renderer.setSize(view.clientWidth, view.clientHeight, false);
    this.camera.aspect = view.clientWidth / Math.max(1, view.clientHeight);
    this.camera.updateProjectionMatrix();
    this.render();
  }

  render() {
    this.renderer.render(this.world, this.camera);
  }

  // Frame k, fetched once and cached.
  frame(k) {
    return cached(this.frames, k, async () => parseFrame(this.scene, await get(`/api/frame/${k}`)));
  }

  // The shown field's values per drawn triangle at frame k, fetched once and cached.
  fieldValues(k) {
    if (this.scene.bodies.length === 0) return Promise.resolve(null);
    const field = this.field;
    return cached(this.fields, `${k}/${field}`, async () => new Float32Array(await get(`/api/field/${k}/${field}`)));
  }

  // Starts fetching frames k .. k + n - 1 (and their field) ahead of showing them.
  prefetch(k, n) {
    for (let j = k; j < Math.min(k + n, this.frameCount); j++) {
      this.frame(j).catch(() => {});
      this.fieldValues(j).catch(() => {});
    }
  }

  // The colour range of the field over the run (or, live, the frames so far).
  async fetchRange() {
    if (this.scene.bodies.length > 0) this.range = await get(`/api/range/${this.field}`, 'json');
  }

  // Draws frame k (fetched, with its field and contacts, before anything changes).
  async show(k) {
    k = Math.max(this.firstFrame, Math.min(k, this.frameCount - 1));
    const [f, values, contacts] = await Promise.all([
      this.frame(k),
      this.fieldValues(k),
      $('show-contacts').checked ? get(`/api/contacts/${k}`, 'json') : [],
    ]);
    this.current = k;
    this.shown = f;
    let [min, max] = !values ? [0, 0] : $('range-mode').value === 'frame' ? range(values) : this.range;
    if (values && this.scene.live && $('range-mode').value === 'run') {
      // Live, the run's range grows with the frames shown between refreshes.
      const [low, high] = range(values);
      this.range = [min, max] = [Math.min(min, low), Math.max(max, high)];
    }
    let first = 0; // this body's first triangle among all bodies'
    this.scene.bodies.forEach((b, i) => {
      const mesh = this.bodyMeshes[i];
      const position = mesh.geometry.attributes.position.array;
      const colour = mesh.geometry.attributes.color.array;
      const normal = mesh.geometry.attributes.normal.array;
      const p = f.bodies[i];
      const t = b.triangles;
      const scale = max > min ? (COLOUR_STEPS - 1) / (max - min) : 0;
      for (let c = 0; c < t.length; c += 3) {
        // Three corners, then the face's normal and colour for all of them (flat shading).
        for (let a = 0; a < 3; a++) {
          const n = 3 * t[c + a];
          position[3 * (c + a)] = p[n];
          position[3 * (c + a) + 1] = p[n + 1];
          position[3 * (c + a) + 2] = p[n + 2];
        }
        const q = 3 * c;
        const [ux, uy, uz] = [position[q + 3] - position[q], position[q + 4] - position[q + 1], position[q + 5] - position[q + 2]];
        const [vx, vy, vz] = [position[q + 6] - position[q], position[q + 7] - position[q + 1], position[q + 8] - position[q + 2]];
        let [nx, ny, nz] = [uy * vz - uz * vy, uz * vx - ux * vz, ux * vy - uy * vx];
        const length = Math.hypot(nx, ny, nz) || 1;
        [nx, ny, nz] = [nx / length, ny / length, nz / length];
        const v = values[first + c / 3];
        const step = Number.isNaN(v) ? 0 : Math.min(COLOUR_STEPS - 1, Math.max(0, Math.round((v - min) * scale)));
        for (let a = 0; a < 3; a++) {
          const r = q + 3 * a;
          normal[r] = nx;
          normal[r + 1] = ny;
          normal[r + 2] = nz;
          colour[r] = this.table[3 * step];
          colour[r + 1] = this.table[3 * step + 1];
          colour[r + 2] = this.table[3 * step + 2];
        }
      }
      first += t.length / 3;
      mesh.geometry.attributes.position.needsUpdate = true;
      mesh.geometry.attributes.color.needsUpdate = true;
      mesh.geometry.attributes.normal.needsUpdate = true;
    });
    this.rigidMeshes.forEach((m, r) => m && m.matrix.copy(f.poses[r]));
    this.axes.forEach((a, r) => {
      if (!a) return;
      a.matrix.copy(f.poses[r]);
      a.visible = $('show-frames').checked;
    });
    this.drawJoints(f);
    this.drawContacts(contacts);
    $('colour-bar').hidden = !values;
    $('colour-name').textContent = this.field;
    $('colour-max').textContent = label(max);
    $('colour-min').textContent = label(min);
    $('colour-gradient').style.background = this.colours.css();
    $('scrub').value = String(k);
    $('time').textContent = `frame ${k} / ${this.frameCount - 1}, t = ${f.time.toFixed(4)} s`;
    this.plot.setTime(f.time);
    this.render();
    return f;
  }

  drawJoints(f) {
    const on = $('show-joints').checked;
    const points = [];
    for (const j of this.scene.joints) {
      const a = new THREE.Vector3(...j.anchor_a).applyMatrix4(f.poses[j.a]);
      const b = new THREE.Vector3(...j.anchor_b).applyMatrix4(f.poses[j.b]);
      points.push(a, b);
    }
    setPoints(this.joints, points);
    setPoints(this.jointPoints, points);
    this.joints.visible = this.jointPoints.visible = on;
  }

  drawContacts(contacts) {
    const length = 0.05 * this.extent;
    const segments = [];
    const points = [];
    for (const c of contacts) {
      const p = new THREE.Vector3(c[0], c[1], c[2]);
      points.push(p);
      segments.push(p, p.clone().addScaledVector(new THREE.Vector3(c[3], c[4], c[5]), length));
    }
    setPoints(this.contacts, segments);
    setPoints(this.contactPoints, points);
    this.contacts.visible = this.contactPoints.visible = $('show-contacts').checked;
  }

  setBodiesVisible(on) {
    for (const m of [...this.bodyMeshes, ...this.rigidMeshes]) if (m) m.visible = on;
    this.render();
  }

  // Screen pixel (CSS pixels from the canvas's top left) of a world point.
  screenPoint(p) {
    const v = new THREE.Vector3(...p).project(this.camera);
    const c = $('canvas');
    return [((v.x + 1) / 2) * c.clientWidth, ((1 - v.y) / 2) * c.clientHeight];
  }

  // The screen box of the drawn bodies at the shown frame (bounded ones only).
  bodyScreenBox() {
    const box = [Infinity, Infinity, -Infinity, -Infinity];
    const add = (x, y, z) => {
      const [sx, sy] = this.screenPoint([x, y, z]);
      box[0] = Math.min(box[0], sx); box[1] = Math.min(box[1], sy);
      box[2] = Math.max(box[2], sx); box[3] = Math.max(box[3], sy);
    };
    this.shown.bodies.forEach((p) => { for (let i = 0; i < p.length; i += 3) add(p[i], p[i + 1], p[i + 2]); });
    this.rigidMeshes.forEach((m, r) => {
      if (!m || this.scene.rigid[r].unbounded) return;
      const v = this.scene.rigid[r].vertices;
      for (let i = 0; i < v.length; i += 3) {
        const w = new THREE.Vector3(v[i], v[i + 1], v[i + 2]).applyMatrix4(this.shown.poses[r]);
        add(w.x, w.y, w.z);
      }
    });
    return box;
  }

  // The world position of rigid body r's centre or deformable body b's drawn node.
  rigidCentre(r) {
    return new THREE.Vector3().setFromMatrixPosition(this.shown.poses[r]).toArray();
  }
}

// Shift + drag on a dynamic rigid body or a deformable body: a spring to
// the pointer, through the live drag command.
function enableDrag(viewer) {
  const canvas = $('canvas');
  const ray = new THREE.Raycaster();
  let drag = null;
  let sending = false;
  let pending = null;
  const pointer = (e) => {
    const r = canvas.getBoundingClientRect();
    return new THREE.Vector2(((e.clientX - r.left) / r.width) * 2 - 1, -((e.clientY - r.top) / r.height) * 2 + 1);
  };
  const send = async (body) => {
    pending = body;
    if (sending) return;
    sending = true;
    while (pending) {
      const b = pending;
      pending = null;
      await post('drag', b).catch(showError);
    }
    sending = false;
  };
  canvas.addEventListener('pointerdown', (e) => {
    if (!e.shiftKey) return;
    ray.setFromCamera(pointer(e), viewer.camera);
    const targets = [
      ...viewer.bodyMeshes.map((m, b) => [m, { body: b }]),
      ...viewer.rigidMeshes.map((m, r) => [m, { rigid: r }]).filter(([m, g]) => m && viewer.scene.rigid[g.rigid].motion === 'dynamic'),
    ];
    const hits = ray.intersectObjects(targets.map(([m]) => m), false);
    if (hits.length === 0) return;
    const hit = hits[0];
    const grab = targets.find(([m]) => m === hit.object)[1];
    if (grab.body !== undefined) {
      const b = viewer.scene.bodies[grab.body];
      const p = viewer.shown.bodies[grab.body];
      const corners = [0, 1, 2].map((c) => b.triangles[3 * hit.faceIndex + c]);
      const distance = (n) => hit.point.distanceTo(new THREE.Vector3(p[3 * n], p[3 * n + 1], p[3 * n + 2]));
      const nearest = corners.reduce((a, n) => (distance(n) < distance(a) ? n : a));
      grab.node = b.nodes[nearest];
    } else {
      grab.point = hit.point.toArray();
    }
    const normal = viewer.camera.getWorldDirection(new THREE.Vector3());
    drag = { grab, plane: new THREE.Plane().setFromNormalAndCoplanarPoint(normal, hit.point), from: hit.point.clone() };
    viewer.controls.enabled = false;
    canvas.setPointerCapture(e.pointerId);
    send({ ...grab, target: hit.point.toArray() });
    e.preventDefault();
  });
  canvas.addEventListener('pointermove', (e) => {
    if (!drag) return;
    ray.setFromCamera(pointer(e), viewer.camera);
    const target = ray.ray.intersectPlane(drag.plane, new THREE.Vector3());
    if (!target) return;
    setPoints(viewer.spring, [drag.from, target]);
    viewer.spring.visible = true;
    viewer.render();
    send({ target: target.toArray() });
  });
  const end = () => {
    if (!drag) return;
    drag = null;
    viewer.controls.enabled = true;
    viewer.spring.visible = false;
    pending = null;
    post('release').catch(showError);
    viewer.render();
  };
  canvas.addEventListener('pointerup', end);
  canvas.addEventListener('pointercancel', end);
}

async function main() {
  const scene = await get('/api/scene', 'json');
  const viewer = new Viewer(scene);
  viewer.plot = new Plot($('plot'), $('series'));
  window.piola = viewer;
  const select = $('field');
  select.replaceChildren(...scene.fields.map((f) => new Option(f, f)));
  select.value = viewer.field;
  const refreshStats = async () => viewer.plot.setCsv(await get('/api/stats', 'text'));
  const refreshStatus = async () => {
    const status = await get('/api/status', 'json');
    viewer.frameCount = status.frames;
    viewer.firstFrame = status.first || 0;
    viewer.status = status;
    $('scrub').min = String(viewer.firstFrame);
    $('scrub').max = String(status.frames - 1);
    if (scene.live) {
      $('simulation-run').textContent = status.running ? 'Pause' : 'Run';
      $('message').textContent = status.error ? `simulation stopped: ${status.error}` : '';
    }
    return status;
  };
  await refreshStatus();
  await refreshStats().catch(showError);
  await viewer.fetchRange();
  await viewer.show(0);

  const redraw = () => viewer.show(viewer.current).catch(showError);
  select.addEventListener('change', async () => {
    viewer.field = select.value;
    await viewer.fetchRange().catch(showError);
    redraw();
  });
  $('range-mode').addEventListener('change', redraw);
  for (const id of ['show-contacts', 'show-frames', 'show-joints']) $(id).addEventListener('change', redraw);
  viewer.controls.addEventListener('change', () => viewer.render());
  $('scrub').addEventListener('input', () => viewer.show(Number($('scrub').value)).catch(showError));
  $('previous').addEventListener('click', () => viewer.show(viewer.current - 1).catch(showError));
  $('next').addEventListener('click', () => viewer.show(viewer.current + 1).catch(showError));
  const play = () => {
    viewer.playing = !viewer.playing;
    $('play').textContent = viewer.playing ? 'Pause' : 'Play';
    if (viewer.playing) tick();
  };
  $('play').addEventListener('click', play);
  window.addEventListener('keydown', (e) => {
    if (e.target.tagName === 'INPUT' || e.target.tagName === 'SELECT') return;
    if (e.key === ' ') { play(); e.preventDefault(); }
    if (e.key === 'ArrowLeft') viewer.show(viewer.current - 1).catch(showError);
    if (e.key === 'ArrowRight') viewer.show(viewer.current + 1).catch(showError);
  });
  // Playback at the scene's frame rate: each frame shown once it has arrived.
  const tick = async () => {
    while (viewer.playing) {
      const started = performance.now();
      const last = viewer.frameCount - 1;
      const follow = scene.live && viewer.status.running;
      if (viewer.current >= last && !follow) { play(); break; }
      if (viewer.current < last) {
        await viewer.show(viewer.current + 1).catch((e) => { showError(e); viewer.playing = false; });
        // Fetch the next frames while this one is on screen.
        viewer.prefetch(viewer.current + 1, PREFETCH);
      }
      const wait = 1000 / scene.frame_rate - (performance.now() - started);
      await new Promise((r) => setTimeout(r, Math.max(0, wait)));
    }
  };

  if (scene.live) {
    $('live-controls').hidden = false;
    $('simulation-run').addEventListener('click', async () => {
      const running = viewer.status.running;
      await post(running ? 'pause' : 'resume').catch(showError);
      await refreshStatus();
      if (!running && !viewer.playing) play();
    });
    $('simulation-step').addEventListener('click', async () => {
      const status = await post('step').catch(showError);
      if (!status) return;
      await refreshStatus();
      await viewer.show(status.frames - 1).catch(showError);
    });
    $('simulation-reset').addEventListener('click', async () => {
      await post('reset').catch(showError);
      viewer.frames.clear();
      viewer.fields.clear();
      await viewer.fetchRange().catch(showError);
      await refreshStatus();
      await viewer.show(0).catch(showError);
    });
    enableDrag(viewer);
    let polling = false;
    let ranged = performance.now();
    let rangedFrames = viewer.frameCount;
    setInterval(async () => {
      if (polling) return;
      polling = true;
      try {
        await refreshStatus();
        await refreshStats();
        // The range over the frames so far, every RANGE_MS while they grow.
        if (viewer.frameCount !== rangedFrames && performance.now() - ranged > RANGE_MS) {
          rangedFrames = viewer.frameCount;
          ranged = performance.now();
          await viewer.fetchRange();
        }
      } catch (e) {
        showError(e);
      }
      polling = false;
    }, POLL_MS);
    if (viewer.status.running) play();
  }
  viewer.ready = true;
}

main().catch(showError);
