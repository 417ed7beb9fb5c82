// jishou roof viewer: shows the roof.glb embedded (base64) in viewer.html.
// Bundled by scripts/build_web.sh into one classic IIFE script, so the page works from file://
// (no module imports, no fetch) as well as from any static server.
import {
  Box3, Box3Helper, Color, DirectionalLight, DoubleSide, HemisphereLight, MeshStandardMaterial,
  PerspectiveCamera, Raycaster, Scene, SRGBColorSpace, Vector2, Vector3, WebGLRenderer,
} from 'three';
import { OrbitControls } from 'three/examples/jsm/controls/OrbitControls.js';
import { GLTFLoader } from 'three/examples/jsm/loaders/GLTFLoader.js';

const COLOURS = { placed: '#34c15a', rejected: '#e0443e', unknown: '#8a8f98', roof: '#7d746a', background: '#1d2128', highlight: '#f2c744' };
// RMS ramp in millimetres; the legend is drawn from the same stops so the two always agree.
const RMS_STOPS = [[0, '#1a9850'], [5, '#91cf60'], [10, '#fee08b'], [15, '#fc8d59'], [20, '#d73027']];
const CLICK_SLOP_PX = 5; // a pointer that moved further than this was an orbit drag, not a pick
const $ = (id) => document.getElementById(id);

// ---------- page state ----------

function setState(state, message, isError = false) {
  document.body.dataset.state = state;
  const box = $('message');
  box.hidden = !message;
  box.className = isError ? 'error' : '';
  box.textContent = message || '';
}

// ---------- loading ----------

function decodeEmbeddedGlb() {
  const el = $('jishou-glb');
  const text = el ? el.textContent.replace(/\s+/g, '') : '';
  // An unfilled template still holds the placeholder braces; say so rather than fail in atob.
  if (!text || text.includes('{')) throw new Error('no roof model is embedded in this page.');
  const raw = atob(text);
  const bytes = new Uint8Array(raw.length);
  for (let i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
  // GLTFLoader would take other bytes for glTF JSON and report a baffling parse error.
  if (String.fromCharCode(...bytes.subarray(0, 4)) !== 'glTF') throw new Error('the embedded model is not a binary glTF (.glb) file.');
  return bytes.buffer;
}

function parseGlb(buffer) {
  return new Promise((resolve, reject) => {
    new GLTFLoader().parse(buffer, '', resolve, (err) => reject(err instanceof Error ? err : new Error(String(err))));
  });
}

function childNamed(parent, name) {
  // GLTFLoader keeps the file's node name in userData.name unless extras override it.
  return parent.children.find((c) => c.name === name || c.userData.name === name) || null;
}

function readModel(scene) {
  const root = scene.getObjectByName('jishou') || scene;
  const groups = { components: childNamed(root, 'components'), roof: childNamed(root, 'roof'), scan: childNamed(root, 'scan') };
  const nodes = groups.components ? groups.components.children : [];
  const components = nodes.map((object) => ({ object, extras: object.userData || {}, material: null, item: null }));
  return { scene, root, info: root.userData || {}, groups, components };
}

// ---------- materials ----------

function meshesOf(object) {
  const out = [];
  object.traverse((o) => { if (o.isMesh) out.push(o); });
  return out;
}

function ensureNormals(mesh) {
  // A writer may omit normals; lighting without them would paint the mesh black.
  if (!mesh.geometry.attributes.normal) mesh.geometry.computeVertexNormals();
}

function prepareMaterials(model) {
  for (const comp of model.components) {
    comp.material = new MeshStandardMaterial({ roughness: 0.55, metalness: 0.05, side: DoubleSide });
    for (const mesh of meshesOf(comp.object)) { ensureNormals(mesh); mesh.material = comp.material; }
  }
  if (model.groups.roof) {
    // Polygon offset pushes the roof back so components sitting on it do not z-fight.
    const roof = new MeshStandardMaterial({ color: COLOURS.roof, roughness: 0.9, side: DoubleSide,
      polygonOffset: true, polygonOffsetFactor: 1, polygonOffsetUnits: 1 });
    for (const mesh of meshesOf(model.groups.roof)) { ensureNormals(mesh); mesh.material = roof; }
  }
  if (model.groups.scan) {
    model.groups.scan.traverse((o) => {
      if (!o.isPoints) return;
      o.material.size = 2;
      o.material.sizeAttenuation = false;
      o.material.color.set(o.material.vertexColors ? '#ffffff' : '#c9cdd3');
    });
  }
}

// ---------- colours ----------

function hexToRgb(hex) {
  const v = parseInt(hex.slice(1), 16);
  return [(v >> 16) & 255, (v >> 8) & 255, v & 255];
}

function rampRgb(mm) {
  const x = Math.min(Math.max(mm, RMS_STOPS[0][0]), RMS_STOPS[RMS_STOPS.length - 1][0]);
  let i = 1;
  while (i < RMS_STOPS.length - 1 && x > RMS_STOPS[i][0]) i++;
  const [x0, c0] = RMS_STOPS[i - 1];
  const [x1, c1] = RMS_STOPS[i];
  const t = (x - x0) / (x1 - x0);
  const a = hexToRgb(c0), b = hexToRgb(c1);
  return a.map((v, k) => Math.round(v + (b[k] - v) * t));
}

function isNumber(v) { return typeof v === 'number' && Number.isFinite(v); }

function componentCss(comp, mode) {
  const e = comp.extras;
  if (mode === 'rms') return isNumber(e.rms_m) ? `rgb(${rampRgb(e.rms_m * 1000).join(',')})` : COLOURS.unknown;
  return COLOURS[e.status] || COLOURS.unknown;
}

function applyColours(view) {
  for (const comp of view.model.components) {
    comp.material.color.setStyle(componentCss(comp, view.colourBy), SRGBColorSpace);
    // A faint glow marks the selection even where its outline box is hidden behind the roof.
    comp.material.emissive.set(comp === view.selected ? '#4a3c00' : '#000000');
    if (comp.item) comp.item.querySelector('.dot').style.background = componentCss(comp, view.colourBy);
  }
  drawLegend(view.colourBy);
}

function drawLegend(mode) {
  const legend = $('legend');
  legend.replaceChildren();
  if (mode === 'rms') {
    const ramp = el('div', { id: 'ramp' });
    const stops = RMS_STOPS.map(([mm, c]) => `${c} ${(100 * mm) / RMS_STOPS[RMS_STOPS.length - 1][0]}%`);
    ramp.style.background = `linear-gradient(to right, ${stops.join(', ')})`;
    const ticks = el('div', { id: 'ramp-ticks' }, RMS_STOPS.map(([mm], i) =>
      el('span', {}, i === RMS_STOPS.length - 1 ? `≥${mm} mm` : `${mm}`)));
    legend.append(ramp, ticks, swatchLine([['no RMS', COLOURS.unknown]]));
  } else {
    legend.append(swatchLine([['placed', COLOURS.placed], ['rejected', COLOURS.rejected]]));
  }
}

function swatchLine(entries) {
  const line = el('div');
  for (const [label, colour] of entries) {
    const sw = el('span', { className: 'swatch' });
    sw.style.background = colour;
    line.append(sw, label);
  }
  return line;
}

// ---------- DOM helpers ----------

function el(tag, props = {}, children = []) {
  const node = Object.assign(document.createElement(tag), props);
  node.append(...[].concat(children));
  return node;
}

function fmt(v, digits) {
  if (v === null || v === undefined || v === '') return '—';
  return isNumber(v) && digits !== undefined ? v.toFixed(digits) : String(v);
}

// ---------- side panel ----------

function fillHeader(model) {
  const info = model.info;
  const lines = [];
  if (info.building !== undefined) lines.push(`building ${info.building}`);
  if (info.frame) lines.push(`frame: ${info.frame}`);
  if (Array.isArray(info.survey_offset)) lines.push(`survey offset: ${info.survey_offset.map((v) => fmt(v, 2)).join(', ')}`);
  $('subtitle').replaceChildren(...lines.map((line) => el('div', {}, line)));
  const title = $('title');
  if (typeof info.name === 'string' && info.name && info.name !== 'jishou' && !title.textContent.includes(info.name)) {
    title.append(el('span', { id: 'building-name' }, info.name));
  }
}

function fillCounts(model) {
  const n = model.components.length;
  const placed = model.components.filter((c) => c.extras.status === 'placed').length;
  const rejected = model.components.filter((c) => c.extras.status === 'rejected').length;
  $('component-count').textContent = String(n);
  $('count-detail').textContent = `· ${placed} placed · ${rejected} rejected`;
  Object.assign(document.body.dataset, { components: n, placed, rejected });
}

function fillList(view) {
  const list = $('list');
  for (const comp of view.model.components) {
    const e = comp.extras;
    comp.item = el('li', { title: `${fmt(e.name_english)} — ${fmt(e.status)}` }, [
      el('span', { className: 'dot' }),
      el('span', { className: 'det' }, fmt(e.detection)),
      el('span', {}, `${fmt(e.code)} ${e.name_hanzi || ''}`),
    ]);
    comp.item.addEventListener('click', () => select(view, comp));
    list.append(comp.item);
  }
}

function propsRows(e) {
  const mm = isNumber(e.rms_m) ? `${(e.rms_m * 1000).toFixed(1)} mm` : '—';
  // coverage is a fraction of the template surface the scan supports; people read it as a percentage.
  const cov = isNumber(e.coverage) ? `${(e.coverage * 100).toFixed(0)} %` : '—';
  const scale = ['x', 'y', 'z'].map((a) => `${a} ${fmt(e[`scale_${a}`], 3)}`).join(' · ');
  const lod = e.lod === undefined && e.lod_reached === undefined ? '—' : `${fmt(e.lod)} (reached ${fmt(e.lod_reached)})`;
  return [
    ['detection', fmt(e.detection)], ['code', fmt(e.code)], ['status', null], ['reason', fmt(e.reason)],
    ['RMS', mm], ['coverage', cov], ['scale', scale], ['confidence', fmt(e.confidence, 2)],
    ['category', fmt(e.category)], ['beast', fmt(e.beast)], ['class', fmt(e.class)], ['LOD', lod],
  ];
}

function showProps(comp) {
  const panel = $('props');
  const e = comp.extras;
  const badge = el('span', { className: `badge ${e.status === 'rejected' ? 'rejected' : 'placed'}` }, fmt(e.status));
  const rows = propsRows(e).map(([k, v]) => el('tr', {}, [el('th', {}, k), el('td', {}, v === null ? badge : v)]));
  panel.replaceChildren(
    el('div', { className: 'hanzi' }, e.name_hanzi || fmt(e.code)),
    el('div', { className: 'names' }, [fmt(e.name_pinyin), ' · ', fmt(e.name_english)]),
    el('table', {}, el('tbody', {}, rows)));
}

function showPropsMessage(text) {
  $('props').replaceChildren(el('p', { className: 'hint' }, text));
}

// ---------- selection ----------

function select(view, comp) {
  view.selected = comp;
  for (const c of view.model.components) c.item.classList.toggle('selected', c === comp);
  document.body.dataset.selected = comp ? String(comp.extras.detection) : '';
  if (comp) {
    showProps(comp);
    comp.item.scrollIntoView({ block: 'nearest' });
  } else {
    showPropsMessage('Click a component to see its fit.');
  }
  updateHighlight(view);
  applyColours(view);
  render(view);
}

function updateHighlight(view) {
  if (!view.scene) return;
  if (view.highlight) { view.scene.remove(view.highlight); view.highlight.dispose(); view.highlight = null; }
  if (!view.selected) return;
  view.highlight = new Box3Helper(new Box3().setFromObject(view.selected.object), new Color(COLOURS.highlight));
  view.scene.add(view.highlight);
}

function selectFromQuery(view) {
  const wanted = new URLSearchParams(location.search).get('select');
  if (wanted === null) return;
  const comp = view.model.components.find((c) => String(c.extras.detection) === wanted);
  if (comp) select(view, comp);
  else showPropsMessage(`No component with detection “${wanted}”.`);
}

function componentOf(view, object) {
  // A hit lands on a mesh somewhere below the component node; climb to the node itself.
  let o = object;
  while (o && o.parent !== view.model.groups.components) o = o.parent;
  return view.model.components.find((c) => c.object === o) || null;
}

function pick(view, event) {
  const groups = view.model.groups;
  if (!groups.components || !groups.components.visible) return null;
  const rect = view.renderer.domElement.getBoundingClientRect();
  const ndc = new Vector2(((event.clientX - rect.left) / rect.width) * 2 - 1, -((event.clientY - rect.top) / rect.height) * 2 + 1);
  const ray = new Raycaster();
  ray.setFromCamera(ndc, view.camera);
  const hit = ray.intersectObject(groups.components, true)[0];
  return hit ? componentOf(view, hit.object) : null;
}

// ---------- 3D view ----------

function hasWebGL2() {
  try {
    return !!document.createElement('canvas').getContext('webgl2');
  } catch {
    return false;
  }
}

function tryCreateView(view) {
  if (!hasWebGL2()) return false;
  try {
    createView(view);
    return true;
  } catch (err) {
    // three throws when the context cannot be made even though the probe succeeded (blocklisted GPU, lost context).
    console.error(err);
    if (view.renderer) view.renderer.domElement.remove();
    view.renderer = null;
    return false;
  }
}

// The first view: the roof and its components (a site scan reaches metres past the eaves and would
// leave the beasts a few pixels tall); the whole model when neither is there.
function homeBox(model) {
  const box = new Box3();
  for (const g of [model.groups.components, model.groups.roof])
    if (g && g.children.length + (g.isMesh ? 1 : 0) > 0) box.union(new Box3().setFromObject(g));
  return box.isEmpty() ? new Box3().setFromObject(model.root) : box;
}

function frameCamera(view, box) {
  const centre = box.getCenter(new Vector3());
  const radius = Math.max(box.getSize(new Vector3()).length() / 2, 1e-3);
  const fov = (view.camera.fov * Math.PI) / 180;
  const dist = (radius / Math.sin(fov / 2)) * 1.05;
  // Look from the front-right and above, the way one first sees a hall from its courtyard.
  // About 38 degrees up, so both slopes of a steep palace roof show.
  const dir = new Vector3(0.55, 0.85, 0.95).normalize();
  view.camera.position.copy(centre).addScaledVector(dir, dist);
  view.camera.near = dist / 500;
  view.camera.far = dist * 10;
  view.camera.updateProjectionMatrix();
  view.controls.target.copy(centre);
  view.controls.update();
}

function createView(view) {
  const container = $('view');
  const renderer = new WebGLRenderer({ antialias: true });
  renderer.setPixelRatio(window.devicePixelRatio || 1);
  renderer.setClearColor(COLOURS.background);
  container.prepend(renderer.domElement);
  const scene = new Scene();
  scene.add(view.model.scene);
  const camera = new PerspectiveCamera(40, 1, 0.1, 1000);
  // The key light rides with the camera, so whatever side one orbits to is lit.
  // It comes from the upper left so that roof planes of different slope read as different shades.
  const key = new DirectionalLight('#ffffff', 2.6);
  key.position.set(-0.6, 1, 0.4);
  camera.add(key);
  scene.add(camera, new HemisphereLight('#ffffff', '#3a342d', 0.7));
  const controls = new OrbitControls(camera, renderer.domElement);
  Object.assign(view, { renderer, scene, camera, controls });
  controls.addEventListener('change', () => render(view));
  resize(view);
  new ResizeObserver(() => resize(view)).observe(container);
  frameCamera(view, homeBox(view.model));
  listenForPicks(view);
}

function listenForPicks(view) {
  const canvas = view.renderer.domElement;
  let down = null;
  canvas.addEventListener('pointerdown', (e) => { down = [e.clientX, e.clientY]; });
  canvas.addEventListener('pointerup', (e) => {
    const start = down;
    down = null;
    if (start && Math.hypot(e.clientX - start[0], e.clientY - start[1]) <= CLICK_SLOP_PX) select(view, pick(view, e));
  });
  // Double-click re-centres the orbit: on a component to inspect it, on empty space to see everything.
  canvas.addEventListener('dblclick', (e) => {
    const comp = pick(view, e);
    frameCamera(view, comp ? new Box3().setFromObject(comp.object) : homeBox(view.model));
  });
}

function resize(view) {
  const box = $('view');
  const w = Math.max(box.clientWidth, 1), h = Math.max(box.clientHeight, 1);
  view.renderer.setSize(w, h, false);
  view.camera.aspect = w / h;
  view.camera.updateProjectionMatrix();
  render(view);
}

function render(view) {
  if (view.renderer) view.renderer.render(view.scene, view.camera);
}

// ---------- controls ----------

function wireToggle(view, id, object) {
  const box = $(id);
  if (!object) {
    box.checked = false;
    box.disabled = true;
    box.parentElement.classList.add('absent');
    box.parentElement.title = 'not in this model';
    return;
  }
  box.addEventListener('change', () => { object.visible = box.checked; render(view); });
}

function wireControls(view) {
  const g = view.model.groups;
  wireToggle(view, 'show-components', g.components);
  wireToggle(view, 'show-roof', g.roof);
  wireToggle(view, 'show-scan', g.scan);
  const colourBy = $('colour-by');
  // ?colour=rms opens the page in that mode (handy for links and screenshots).
  const asked = new URLSearchParams(location.search).get('colour');
  if ([...colourBy.options].some((o) => o.value === asked)) colourBy.value = asked;
  view.colourBy = colourBy.value;
  colourBy.addEventListener('change', () => { view.colourBy = colourBy.value; applyColours(view); render(view); });
}

// ---------- main ----------

async function main() {
  // The template fills the title once, into <title>; the heading repeats it, error or not.
  $('title').textContent = document.title;
  try {
    const gltf = await parseGlb(decodeEmbeddedGlb());
    const view = { model: readModel(gltf.scene), selected: null, highlight: null, colourBy: 'status' };
    prepareMaterials(view.model);
    fillHeader(view.model);
    fillCounts(view.model);
    fillList(view);
    wireControls(view);
    // Without WebGL the data is still worth browsing: list and panel work, only the 3D view is missing.
    const webgl = tryCreateView(view);
    applyColours(view);
    selectFromQuery(view);
    render(view);
    if (webgl) setState('ready');
    else setState('no-webgl', 'WebGL 2 is not available in this browser, so the 3D view cannot be shown.\n' +
      'The component list and properties still work. Try another browser or enable hardware acceleration.');
  } catch (err) {
    console.error(err);
    setState('error', `Could not show the roof model: ${err && err.message ? err.message : err}`, true);
  }
}

if (document.readyState === 'loading') document.addEventListener('DOMContentLoaded', main);
else main();
