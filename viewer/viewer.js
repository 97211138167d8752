// hmcrad view: draws window.HMCRAD_SCENE (scene.js, written by `hmcrad view`) with three.js. Colours are
// computed as `hmcrad render` computes its PNG: radiance x exposure, the tone curve, then the sRGB
// encoding (three.js's output colour space), so the scene camera's first picture matches the render.
(function () {
  'use strict';
  const D = window.HMCRAD_SCENE;
  const params = new URLSearchParams(window.location.search);
  const TONES = {
    aces: (x) => Math.min(1, (x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)),
    reinhard: (x) => x / (1 + x),
    clip: (x) => Math.min(x, 1),
  };
  const tone = TONES[D.tone];

  const renderer = new THREE.WebGLRenderer({ antialias: true, preserveDrawingBuffer: true });
  renderer.outputColorSpace = THREE.SRGBColorSpace;
  renderer.setPixelRatio(1);
  renderer.setSize(window.innerWidth, window.innerHeight);
  document.body.appendChild(renderer.domElement);
  const scene = new THREE.Scene();
  scene.background = new THREE.Color(0, 0, 0);
  const camera = new THREE.PerspectiveCamera(D.camera.vfov, window.innerWidth / window.innerHeight, 0.001, 1e4);

  // Meshes keep their linear radiance; colours are recomputed from it whenever the exposure changes.
  const coloured = [];
  function surface(positions, radiance, indices, transparent) {
    const g = new THREE.BufferGeometry();
    g.setAttribute('position', new THREE.Float32BufferAttribute(positions, 3));
    g.setAttribute('color', new THREE.Float32BufferAttribute(new Float32Array(radiance.length), 3));
    g.setIndex(indices);
    const m = new THREE.Mesh(g, new THREE.MeshBasicMaterial({ vertexColors: true, side: THREE.FrontSide }));
    coloured.push({ mesh: m, radiance: radiance });
    scene.add(m);
    return m;
  }
  function quadIndices(n) {
    const idx = [];
    for (let q = 0; q < n; q++) idx.push(4 * q, 4 * q + 1, 4 * q + 2, 4 * q, 4 * q + 2, 4 * q + 3);
    return idx;
  }
  function perCorner(rgb) {  // one value per quad -> the same on its four corners
    const out = new Float32Array(rgb.length * 4);
    for (let q = 0; q < rgb.length / 3; q++)
      for (let c = 0; c < 4; c++) out.set(rgb.slice(3 * q, 3 * q + 3), 12 * q + 3 * c);
    return out;
  }

  const L = D.leaves;
  const nLeaves = L.patch.length;
  const constant = surface(L.corners, perCorner(L.radiance), quadIndices(nLeaves));
  const interpolated = surface(D.interpolated.positions, D.interpolated.radiance, D.interpolated.indices);
  surface(D.lights.corners, perCorner(D.lights.radiance), quadIndices(D.lights.radiance.length / 3));

  // Leaf edges, drawn over the constant leaves (as render --show-mesh darkens them).
  const edgePositions = [];
  for (let q = 0; q < nLeaves; q++)
    for (let c = 0; c < 4; c++) {
      const a = L.corners.slice(12 * q + 3 * c, 12 * q + 3 * c + 3);
      const b = L.corners.slice(12 * q + 3 * ((c + 1) % 4), 12 * q + 3 * ((c + 1) % 4) + 3);
      edgePositions.push(...a, ...b);
    }
  const edgeGeometry = new THREE.BufferGeometry();
  edgeGeometry.setAttribute('position', new THREE.Float32BufferAttribute(edgePositions, 3));
  const edges = new THREE.LineSegments(edgeGeometry, new THREE.LineBasicMaterial({ color: 0x000000 }));
  edges.material.polygonOffset = true;
  scene.add(edges);
  constant.material.polygonOffset = true;  // lines win the depth test against their own leaves
  constant.material.polygonOffsetFactor = 1;
  constant.material.polygonOffsetUnits = 1;

  // Glass spheres: the view-independent solution has nothing for them (render refracts the room
  // through them); a faint see-through ball, left out with spheres=0.
  for (let i = 0; i < (params.get('spheres') === '0' ? 0 : D.spheres.radii.length); i++) {
    const s = new THREE.Mesh(new THREE.SphereGeometry(D.spheres.radii[i], 64, 32),
      new THREE.MeshBasicMaterial({ color: 0xffffff, transparent: true, opacity: 0.08, depthWrite: false }));
    s.position.fromArray(D.spheres.centres, 3 * i);
    scene.add(s);
  }

  // ---- the controls: each is a function, called by the UI and by URL parameters alike
  let stops = 0;
  function setExposure(s) {
    stops = s;
    const scale = D.exposure_scale * Math.pow(2, stops);
    for (const { mesh, radiance } of coloured) {
      const col = mesh.geometry.getAttribute('color');
      for (let i = 0; i < radiance.length; i++) col.array[i] = tone(scale * radiance[i]);
      col.needsUpdate = true;
    }
    document.getElementById('exposure').value = String(stops);
    document.getElementById('exposure-value').textContent = (stops >= 0 ? '+' : '') + stops.toFixed(1);
    draw();
  }
  function setMode(mode) {
    constant.visible = mode !== 'interpolated';
    interpolated.visible = mode === 'interpolated';
    edges.visible = mode === 'edges';
    document.getElementById('mode').value = mode;
    draw();
  }

  const target = new THREE.Vector3();
  function home() {
    camera.position.fromArray(D.camera.eye);
    camera.up.fromArray(D.camera.up).normalize();
    target.fromArray(D.camera.look_at);
    camera.lookAt(target);
    draw();
  }
  function orbit(azimuthDeg, elevationDeg) {  // turn the eye about the target
    const offset = camera.position.clone().sub(target);
    const s = new THREE.Spherical().setFromVector3(offset.clone().applyQuaternion(upToY()));
    s.theta -= THREE.MathUtils.degToRad(azimuthDeg);
    s.phi = THREE.MathUtils.clamp(s.phi - THREE.MathUtils.degToRad(elevationDeg), 0.01, Math.PI - 0.01);
    offset.setFromSpherical(s).applyQuaternion(upToY().invert());
    camera.position.copy(target).add(offset);
    camera.lookAt(target);
    draw();
  }
  function upToY() { return new THREE.Quaternion().setFromUnitVectors(camera.up, new THREE.Vector3(0, 1, 0)); }
  function walk(forward, right, up) {  // move eye and target together, level with the up direction
    const f = target.clone().sub(camera.position);
    f.addScaledVector(camera.up, -f.dot(camera.up)).normalize();
    const r = f.clone().cross(camera.up).normalize();
    const d = f.multiplyScalar(forward).addScaledVector(r, right).addScaledVector(camera.up, up);
    camera.position.add(d);
    target.add(d);
    camera.lookAt(target);
    draw();
  }
  function dolly(factor) {
    camera.position.sub(target).multiplyScalar(factor).add(target);
    draw();
  }

  // A click: the leaf under the pixel, its irradiance and standard error (W/m^2 per channel).
  const raycaster = new THREE.Raycaster();
  function pick(x, y) {
    const ndc = new THREE.Vector2((x / window.innerWidth) * 2 - 1, -(y / window.innerHeight) * 2 + 1);
    raycaster.setFromCamera(ndc, camera);
    const hit = raycaster.intersectObject(constant)[0];
    const out = document.getElementById('pick');
    if (!hit) {
      out.textContent = 'no surface there';
      return null;
    }
    const leaf = Math.floor(hit.faceIndex / 2);
    const e = L.irradiance.slice(3 * leaf, 3 * leaf + 3), se = L.irradiance_stderr.slice(3 * leaf, 3 * leaf + 3);
    const f = (v) => v.map((x) => x.toPrecision(4)).join(', ');
    out.textContent = `${D.patch_names[L.patch[leaf]]}, leaf ${leaf} at (${hit.point.toArray().map((v) => v.toFixed(3)).join(', ')})\n` +
      `irradiance E = (${f(e)}) W/m^2\nstandard error (${f(se)}) W/m^2`;
    out.dataset.leaf = String(leaf);
    return leaf;
  }

  function draw() { renderer.render(scene, camera); }

  // ---- wiring
  const keys = { KeyW: [0.1, 0, 0], ArrowUp: [0.1, 0, 0], KeyS: [-0.1, 0, 0], ArrowDown: [-0.1, 0, 0],
    KeyA: [0, -0.1, 0], ArrowLeft: [0, -0.1, 0], KeyD: [0, 0.1, 0], ArrowRight: [0, 0.1, 0],
    KeyQ: [0, 0, -0.1], KeyE: [0, 0, 0.1] };
  window.addEventListener('keydown', (ev) => { if (keys[ev.code]) walk(...keys[ev.code]); });
  let drag = null;
  renderer.domElement.addEventListener('pointerdown', (ev) => { drag = { x: ev.clientX, y: ev.clientY, moved: false }; });
  window.addEventListener('pointermove', (ev) => {
    if (!drag) return;
    const dx = ev.clientX - drag.x, dy = ev.clientY - drag.y;
    if (Math.abs(dx) + Math.abs(dy) > 2) drag.moved = true;
    drag.x = ev.clientX, drag.y = ev.clientY;
    if (drag.moved) orbit(dx * 0.3, dy * 0.3);
  });
  window.addEventListener('pointerup', (ev) => { if (drag && !drag.moved) pick(ev.clientX, ev.clientY); drag = null; });
  renderer.domElement.addEventListener('wheel', (ev) => { ev.preventDefault(); dolly(ev.deltaY > 0 ? 1.1 : 1 / 1.1); });
  document.getElementById('mode').addEventListener('change', (ev) => setMode(ev.target.value));
  document.getElementById('exposure').addEventListener('input', (ev) => setExposure(parseFloat(ev.target.value)));
  document.getElementById('home').addEventListener('click', home);
  window.addEventListener('resize', () => {
    renderer.setSize(window.innerWidth, window.innerHeight);
    camera.aspect = window.innerWidth / window.innerHeight;
    camera.updateProjectionMatrix();
    draw();
  });
  document.getElementById('title').textContent = D.title;

  // ---- start: the scene camera, then whatever the URL asks for (scripts and tests drive the page so)
  const nums = (name) => params.get(name).split(',').map(Number);
  if (params.get('ui') === '0') document.getElementById('ui').style.display = 'none';
  home();
  setMode(params.get('mode') || 'constant');
  setExposure(params.has('exposure') ? parseFloat(params.get('exposure')) : 0);
  if (params.has('orbit')) orbit(...nums('orbit'));
  if (params.has('walk')) walk(...nums('walk'));
  if (params.has('pick')) pick(...nums('pick'));
  document.body.dataset.ready = '1';
})();
