// The ddc viewer: asks the server for the character's topology once, then for posed, deformed
// vertices (POST /api/pose, binary little-endian f32 [N, 3]) when a DOF slider moves, and
// plays a motion over the WebSocket /api/stream (one binary message per frame: u32 frame
// index, then the positions). While a motion plays (or its frame slider moves) the DOF
// sliders show that frame's DOF values, fetched once per motion from /api/motion.
import * as THREE from "three";
import { OrbitControls } from "three/addons/controls/OrbitControls.js";

const $ = (id) => document.getElementById(id);
const BACKGROUND = 0x1d2026;

const state = {
  info: null,
  faces: null, // Uint32Array [F*3], vertex indices
  corners: null, // Uint32Array [F*3] vertex index of each corner when uvs split vertices
  dofs: [],
  positions: null, // Float32Array [N*3], the last pose
  normals: null, // Float32Array [N*3]
  geometry: null,
  poses: 0, // poses applied to the mesh
  rendered: 0, // the pose count at the last render
  ready: false,
  inFlight: false,
  pending: null,
  roundTripMs: null,
  motion: 0,
  frame: 0,
  socket: null,
  streamTimes: [],
  renderTimes: [],
  streamed: 0, // stream frames received
  sliders: [], // [{input, out}] per DOF
  motionFrames: new Map(), // motion name → Promise of its DOF frames [T][D]
  frames: null, // the current motion's DOF frames [T][D], once loaded
};

function showError(message) {
  $("error").textContent = message;
}

async function fetchJson(path) {
  const r = await fetch(path);
  if (!r.ok) throw new Error(`${path}: ${r.status}`);
  return r.json();
}

async function requestPose(body) {
  const t0 = performance.now();
  const r = await fetch("/api/pose", {
    method: "POST",
    headers: { "content-type": "application/json", accept: "application/octet-stream" },
    body: JSON.stringify(body),
  });
  if (!r.ok) {
    let message = `${r.status}`;
    try {
      message += `: ${(await r.json()).error}`;
    } catch (_) {
      // not JSON
    }
    throw new Error(message);
  }
  const positions = new Float32Array(await r.arrayBuffer());
  state.roundTripMs = performance.now() - t0;
  return positions;
}

// Coalesces pose requests: one in flight, the newest waiting.
function schedulePose(body) {
  state.pending = body;
  if (state.inFlight) return;
  const next = state.pending;
  state.pending = null;
  state.inFlight = true;
  requestPose(next)
    .then((p) => {
      showError("");
      setPositions(p);
    })
    .catch((e) => showError(`pose: ${e.message}`))
    .finally(() => {
      state.inFlight = false;
      if (state.pending) schedulePose(state.pending);
    });
}

function smoothNormals(p, faces, out) {
  out.fill(0);
  for (let f = 0; f < faces.length; f += 3) {
    const a = 3 * faces[f], b = 3 * faces[f + 1], c = 3 * faces[f + 2];
    const ux = p[b] - p[a], uy = p[b + 1] - p[a + 1], uz = p[b + 2] - p[a + 2];
    const vx = p[c] - p[a], vy = p[c + 1] - p[a + 1], vz = p[c + 2] - p[a + 2];
    const nx = uy * vz - uz * vy, ny = uz * vx - ux * vz, nz = ux * vy - uy * vx;
    for (const i of [a, b, c]) {
      out[i] += nx;
      out[i + 1] += ny;
      out[i + 2] += nz;
    }
  }
  for (let i = 0; i < out.length; i += 3) {
    const l = Math.hypot(out[i], out[i + 1], out[i + 2]) || 1;
    out[i] /= l;
    out[i + 1] /= l;
    out[i + 2] /= l;
  }
}

function setPositions(p) {
  const n = state.info.vertices;
  if (p.length !== 3 * n) {
    showError(`pose: expected ${3 * n} floats, got ${p.length}`);
    return;
  }
  state.positions = p;
  smoothNormals(p, state.faces, state.normals);
  const pos = state.geometry.attributes.position.array;
  const nor = state.geometry.attributes.normal.array;
  if (state.corners) {
    const c = state.corners;
    for (let k = 0; k < c.length; k++) {
      const s = 3 * c[k], d = 3 * k;
      pos[d] = p[s]; pos[d + 1] = p[s + 1]; pos[d + 2] = p[s + 2];
      nor[d] = state.normals[s]; nor[d + 1] = state.normals[s + 1]; nor[d + 2] = state.normals[s + 2];
    }
  } else {
    pos.set(p);
    nor.set(state.normals);
  }
  state.geometry.attributes.position.needsUpdate = true;
  state.geometry.attributes.normal.needsUpdate = true;
  state.geometry.computeBoundingBox();
  state.geometry.computeBoundingSphere();
  state.poses += 1;
}

function buildGeometry(mesh) {
  const faces = Uint32Array.from(mesh.faces);
  state.faces = faces;
  state.normals = new Float32Array(3 * mesh.vertices);
  const g = new THREE.BufferGeometry();
  const withUvs = mesh.uvs.length > 0 && mesh.face_uvs.length === faces.length;
  if (withUvs) {
    // Corners carry their own uv: one geometry vertex per corner.
    state.corners = faces;
    const uv = new Float32Array(2 * faces.length);
    for (let k = 0; k < faces.length; k++) {
      const u = mesh.face_uvs[k];
      uv[2 * k] = mesh.uvs[2 * u];
      uv[2 * k + 1] = mesh.uvs[2 * u + 1];
    }
    g.setAttribute("uv", new THREE.BufferAttribute(uv, 2));
    g.setAttribute("position", new THREE.BufferAttribute(new Float32Array(3 * faces.length), 3));
    g.setAttribute("normal", new THREE.BufferAttribute(new Float32Array(3 * faces.length), 3));
  } else {
    g.setIndex(new THREE.BufferAttribute(faces, 1));
    g.setAttribute("position", new THREE.BufferAttribute(new Float32Array(3 * mesh.vertices), 3));
    g.setAttribute("normal", new THREE.BufferAttribute(new Float32Array(3 * mesh.vertices), 3));
  }
  g.attributes.position.setUsage(THREE.DynamicDrawUsage);
  g.attributes.normal.setUsage(THREE.DynamicDrawUsage);
  state.geometry = g;
  return g;
}

function perSecond(times, now) {
  while (times.length && now - times[0] > 1000) times.shift();
  return times.length;
}

function updateHud(now) {
  const parts = [`${state.info.vertices} vertices`];
  if (state.roundTripMs !== null) parts.push(`pose ${state.roundTripMs.toFixed(1)} ms`);
  if (state.socket) parts.push(`stream ${perSecond(state.streamTimes, now)} fps`);
  parts.push(`render ${perSecond(state.renderTimes, now)} fps`);
  $("hud").textContent = parts.join(" · ");
}

function buildDofSliders() {
  const box = $("dofs");
  state.info.dofs.forEach((d, i) => {
    const row = document.createElement("div");
    row.className = "dof";
    const label = document.createElement("label");
    label.textContent = d.name;
    label.htmlFor = `dof-${i}`;
    const input = document.createElement("input");
    input.type = "range";
    input.id = `dof-${i}`;
    input.dataset.dof = d.name;
    input.min = d.min;
    input.max = d.max;
    input.step = (d.max - d.min) / 1000;
    input.value = d.value;
    const out = document.createElement("output");
    out.textContent = d.value.toFixed(2);
    input.addEventListener("input", () => {
      state.dofs[i] = Number(input.value);
      out.textContent = state.dofs[i].toFixed(2);
      stop();
      schedulePose({ dofs: state.dofs });
    });
    state.sliders.push({ input, out });
    row.append(label, input, out);
    box.append(row);
  });
}

// Shows DOF values on the sliders without posing (the mesh comes from the motion); a later
// slider move poses from them.
function showDofs(values) {
  values.forEach((v, i) => {
    const s = state.sliders[i];
    if (!s) return;
    state.dofs[i] = v;
    s.input.value = v;
    s.out.textContent = v.toFixed(2);
  });
}

function setFrame(f) {
  state.frame = f;
  const m = state.info.motions[state.motion];
  $("frame").value = f;
  $("frameText").textContent = m ? `frame ${f} / ${m.frames - 1}` : "";
  if (state.frames && state.frames[f]) showDofs(state.frames[f]);
}

// Fetches motion i's DOF frames once; the sliders follow them while it is the current motion.
function loadMotionFrames(i) {
  const m = state.info.motions[i];
  if (!m) return;
  if (!state.motionFrames.has(m.name)) {
    const q = new URLSearchParams({ name: m.name });
    state.motionFrames.set(m.name, fetchJson(`/api/motion?${q}`).then((j) => j.frames));
  }
  state.motionFrames
    .get(m.name)
    .then((frames) => {
      if (state.motion !== i) return;
      state.frames = frames;
    })
    .catch((e) => showError(`motion: ${e.message}`));
}

function selectMotion(i) {
  stop();
  state.motion = i;
  state.frames = null;
  const m = state.info.motions[i];
  $("frame").max = m ? m.frames - 1 : 0;
  setFrame(0);
  loadMotionFrames(i);
  if (m) schedulePose({ motion: m.name, frame: 0 });
}

function play() {
  const m = state.info.motions[state.motion];
  if (!m || state.socket) return;
  const proto = location.protocol === "https:" ? "wss" : "ws";
  const q = new URLSearchParams({ motion: m.name, start: String(state.frame) });
  const ws = new WebSocket(`${proto}://${location.host}/api/stream?${q}`);
  ws.binaryType = "arraybuffer";
  ws.onmessage = (ev) => {
    if (!(ev.data instanceof ArrayBuffer) || ev.data.byteLength < 4) return;
    const frame = new DataView(ev.data).getUint32(0, true);
    setPositions(new Float32Array(ev.data, 4));
    setFrame(frame);
    state.streamed += 1;
    state.streamTimes.push(performance.now());
  };
  ws.onclose = () => {
    if (state.socket === ws) {
      state.socket = null;
      $("play").textContent = "Play";
    }
  };
  ws.onerror = () => showError("stream: connection failed");
  state.socket = ws;
  state.streamTimes = [];
  $("play").textContent = "Pause";
}

function stop() {
  if (!state.socket) return;
  const ws = state.socket;
  state.socket = null;
  ws.close();
  $("play").textContent = "Play";
}

function buildMotionList() {
  const list = $("motions");
  state.info.motions.forEach((m, i) => {
    const o = document.createElement("option");
    o.value = String(i);
    o.textContent = `${m.name} (${m.split}, ${m.frames} frames)`;
    list.append(o);
  });
  list.addEventListener("change", () => selectMotion(Number(list.value)));
  $("play").addEventListener("click", () => (state.socket ? stop() : play()));
  $("frame").addEventListener("input", () => {
    stop();
    const m = state.info.motions[state.motion];
    setFrame(Number($("frame").value));
    if (m) schedulePose({ motion: m.name, frame: state.frame });
  });
  $("rest").addEventListener("click", () => {
    stop();
    state.dofs = state.info.dofs.map((d) => d.value);
    document.querySelectorAll("#dofs input").forEach((el, i) => {
      el.value = state.dofs[i];
      el.dispatchEvent(new Event("input"));
    });
  });
  if (!state.info.motions.length) $("play").disabled = true;
}

async function main() {
  const [info, mesh] = await Promise.all([fetchJson("/api/character"), fetchJson("/api/mesh")]);
  state.info = info;
  state.dofs = info.dofs.map((d) => d.value);
  $("summary").textContent =
    `${info.vertices} vertices, ${info.nodes} graph nodes, ${info.dofs.length} DOFs; ` +
    `EGNet${info.deltanet ? " + DeltaNet" : ""}`;

  const view = $("view");
  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.setPixelRatio(1);
  view.prepend(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(BACKGROUND);
  scene.add(new THREE.HemisphereLight(0xffffff, 0x404050, 1.6));
  const sun = new THREE.DirectionalLight(0xffffff, 1.6);
  sun.position.set(2, 4, 3);
  scene.add(sun);
  const camera = new THREE.PerspectiveCamera(35, 1, 0.01, 100);
  const controls = new OrbitControls(camera, renderer.domElement);
  controls.enableDamping = true;

  const geometry = buildGeometry(mesh);
  const material = new THREE.MeshStandardMaterial({
    color: info.texture ? 0xffffff : 0xc8b49a,
    roughness: 0.85,
    side: THREE.DoubleSide,
  });
  if (info.texture && state.corners) {
    const tex = await new THREE.TextureLoader().loadAsync("/api/texture.png");
    tex.colorSpace = THREE.SRGBColorSpace;
    material.map = tex;
  }
  const object = new THREE.Mesh(geometry, material);
  object.frustumCulled = false;
  scene.add(object);

  setPositions(await requestPose({ dofs: state.dofs }));
  const box = geometry.boundingBox;
  const center = box.getCenter(new THREE.Vector3());
  const size = box.getSize(new THREE.Vector3()).length();
  controls.target.copy(center);
  camera.position.copy(center).add(new THREE.Vector3(0, 0.1 * size, 1.9 * size));
  camera.near = size / 100;
  camera.far = size * 100;
  controls.update();

  function resize() {
    const w = Math.max(1, view.clientWidth), h = Math.max(1, view.clientHeight);
    renderer.setSize(w, h, false);
    camera.aspect = w / h;
    camera.updateProjectionMatrix();
  }
  new ResizeObserver(resize).observe(view);
  resize();

  buildDofSliders();
  buildMotionList();
  loadMotionFrames(state.motion);

  // Hooks for the browser test: the mesh's projected box in canvas pixels and the counters.
  window.ddc = {
    get ready() { return state.ready; },
    get poses() { return state.poses; },
    get rendered() { return state.rendered; },
    get streamed() { return state.streamed; },
    // What the sliders show and the frame they should show, read in one go.
    sliders() {
      return {
        frame: state.frame,
        playing: state.socket !== null,
        expected: state.frames ? state.frames[state.frame] : null,
        values: state.sliders.map((s) => Number(s.input.value)),
        min: state.sliders.map((s) => Number(s.input.min)),
        max: state.sliders.map((s) => Number(s.input.max)),
        step: state.sliders.map((s) => Number(s.input.step)),
        rest: state.info.dofs.map((d) => d.value),
      };
    },
    background: new THREE.Color(BACKGROUND).toArray().map((c) => Math.round(255 * c)),
    canvas: renderer.domElement,
    projectedBox() {
      const b = geometry.boundingBox;
      const c = renderer.domElement;
      let x0 = Infinity, y0 = Infinity, x1 = -Infinity, y1 = -Infinity;
      for (let i = 0; i < 8; i++) {
        const v = new THREE.Vector3(
          i & 1 ? b.max.x : b.min.x, i & 2 ? b.max.y : b.min.y, i & 4 ? b.max.z : b.min.z,
        ).project(camera);
        const x = ((v.x + 1) / 2) * c.width, y = ((1 - v.y) / 2) * c.height;
        x0 = Math.min(x0, x); y0 = Math.min(y0, y); x1 = Math.max(x1, x); y1 = Math.max(y1, y);
      }
      const clamp = (v, hi) => Math.max(0, Math.min(hi, Math.round(v)));
      return { x0: clamp(x0, c.width), y0: clamp(y0, c.height), x1: clamp(x1, c.width), y1: clamp(y1, c.height) };
    },
  };

  renderer.setAnimationLoop(() => {
    controls.update();
    renderer.render(scene, camera);
    state.rendered = state.poses;
    state.ready = true;
    const now = performance.now();
    state.renderTimes.push(now);
    updateHud(now);
  });
}

main().catch((e) => {
  showError(`viewer: ${e.message}`);
  console.error(e);
});
