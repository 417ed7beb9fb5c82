// Writes a small roof.glb that follows the contract of jishou's glTF writer, by hand (JSON chunk +
// BIN chunk), so the viewer test does not depend on the C++ writer.
//   node make_test_glb.mjs OUT.glb [--components-only]
// Scene: a hip roof ("roof"), seven ridge ornaments ("components"; one rejected, one with null
// numbers) and a coloured point scan of roof and walls ("scan"), in a z-up survey frame that the
// root node "jishou" turns y-up.
import { writeFileSync } from 'node:fs';

const [out, flag] = process.argv.slice(2);
// --components-only leaves out the optional "roof" and "scan" groups, as a run without them would.
const withRoofAndScan = flag !== '--components-only';
if (!out || (flag !== undefined && withRoofAndScan)) {
  console.error('usage: node make_test_glb.mjs OUT.glb [--components-only]');
  process.exit(2);
}

// ---------- geometry (z-up survey frame, metres) ----------

const sub = (a, b) => a.map((v, i) => v - b[i]);
const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]];
const unit = (a) => { const n = Math.hypot(...a) || 1; return a.map((v) => v / n); };
const lerp3 = (a, b, t) => a.map((v, i) => v + (b[i] - v) * t);

// Flat-shaded, non-indexed triangles: each corner gets its face's normal.
function flatMesh(triangles) {
  const pos = [], nrm = [];
  for (const [a, b, c] of triangles) {
    const n = unit(cross(sub(b, a), sub(c, a)));
    pos.push(...a, ...b, ...c);
    nrm.push(...n, ...n, ...n);
  }
  return { pos: new Float32Array(pos), nrm: new Float32Array(nrm) };
}

const quad = (a, b, c, d) => [[a, b, c], [a, c, d]];

// A unit box standing on its origin (z from 0 to 1), faces wound counter-clockwise from outside.
function boxTriangles() {
  const p = (x, y, z) => [x - 0.5, y - 0.5, z];
  return [
    ...quad(p(0, 0, 0), p(0, 1, 0), p(1, 1, 0), p(1, 0, 0)), ...quad(p(0, 0, 1), p(1, 0, 1), p(1, 1, 1), p(0, 1, 1)),
    ...quad(p(0, 0, 0), p(1, 0, 0), p(1, 0, 1), p(0, 0, 1)), ...quad(p(1, 1, 0), p(0, 1, 0), p(0, 1, 1), p(1, 1, 1)),
    ...quad(p(0, 1, 0), p(0, 0, 0), p(0, 0, 1), p(0, 1, 1)), ...quad(p(1, 0, 0), p(1, 1, 0), p(1, 1, 1), p(1, 0, 1)),
  ];
}

// A tetrahedron standing on its origin: triangular base on z = 0, apex at z = 1.
function tetraTriangles() {
  const a = [0.5, 0, 0], b = [-0.35, 0.45, 0], c = [-0.35, -0.45, 0], top = [0, 0, 1];
  return [[a, c, b], [a, b, top], [b, c, top], [c, a, top]];
}

// Hip roof (wudian): eaves at z = 3 around 20 x 10 m, main ridge at z = 6 from x = -6 to 6.
const EAVES = [[-10, -5, 3], [10, -5, 3], [10, 5, 3], [-10, 5, 3]];
const RIDGE = [[-6, 0, 6], [6, 0, 6]];
function roofTriangles() {
  const [a, b, c, d] = EAVES, [l, r] = RIDGE;
  return [...quad(a, b, r, l), ...quad(c, d, l, r), [b, c, r], [d, a, l]];
}

// ---------- components ----------

// Column-major glTF matrix for translate * rotate-about-z * scale.
function placement(at, yaw, s) {
  const c = Math.cos(yaw), n = Math.sin(yaw);
  return [c * s[0], n * s[0], 0, 0, -n * s[1], c * s[1], 0, 0, 0, 0, s[2], 0, at[0], at[1], at[2], 1];
}

const hip = (corner, t) => lerp3(RIDGE[1], EAVES[corner], t);
const hipYaw = (corner) => { const d = sub(EAVES[corner], RIDGE[1]); return Math.atan2(d[1], d[0]); };

function beast(detection, code, hanzi, pinyin, english, at, yaw, shape, status, more = {}) {
  return { detection, code, hanzi, pinyin, english, at, yaw, shape, status, ...more };
}

const COMPONENTS = [
  beast('d001', 'CW', '鸱吻', 'chīwěn', 'ridge-end dragon', RIDGE[0], 0, 'box', 'placed',
    { category: 'ridge end', scale: [0.6, 0.9, 1.5], rms: 0.0041, coverage: 0.91 }),
  beast('d002', 'CW', '鸱吻', 'chīwěn', 'ridge-end dragon', RIDGE[1], Math.PI, 'box', 'placed',
    { category: 'ridge end', scale: [0.6, 0.9, 1.5], rms: 0.0063, coverage: 0.88 }),
  beast('d003', 'XR', '仙人骑凤', 'xiānrén qí fèng', 'immortal riding a phoenix', hip(1, 0.93), hipYaw(1), 'box', 'placed',
    { scale: [0.35, 0.3, 0.55], rms: 0.0025, coverage: 0.8 }),
  beast('d004', 'L', '龙', 'lóng', 'dragon', hip(1, 0.85), hipYaw(1), 'tetra', 'placed',
    { scale: [0.45, 0.35, 0.5], rms: 0.0089, coverage: 0.74 }),
  beast('d005', 'F', '凤', 'fèng', 'phoenix', hip(1, 0.77), hipYaw(1), 'tetra', 'placed',
    { scale: [0.45, 0.35, 0.5], rms: 0.0121, coverage: 0.69, confidence: null }),
  beast('d006', 'SZ', '狮子', 'shīzi', 'lion', hip(1, 0.69), hipYaw(1), 'tetra', 'placed',
    { scale: [0.45, 0.35, 0.5], rms: 0.0158, coverage: 0.62 }),
  beast('d007', 'TM', '天马', 'tiānmǎ', 'heavenly horse', hip(2, 0.8), hipYaw(2), 'tetra', 'rejected',
    { scale: [0.45, 0.35, null], rms: 0.0274, coverage: 0.31, reason: 'rms 27.4 mm above the 15 mm limit' }),
];

function extrasOf(c) {
  return {
    detection: c.detection, code: c.code, name_hanzi: c.hanzi, name_pinyin: c.pinyin, name_english: c.english,
    category: c.category || 'hip ridge beast', beast: c.english, lod: 2, lod_reached: c.status === 'placed' ? 2 : 1,
    status: c.status, reason: c.reason || '', rms_m: c.rms, coverage: c.coverage,
    scale_x: c.scale[0], scale_y: c.scale[1], scale_z: c.scale[2],
    confidence: 'confidence' in c ? c.confidence : 0.9, class: c.category === 'ridge end' ? 'chiwen' : 'beast',
  };
}

// ---------- scan: noisy coloured samples of roof and walls ----------

function rng(seed) {
  // mulberry32: deterministic, so the fixture is the same on every run.
  return () => {
    seed = (seed + 0x6d2b79f5) | 0;
    let t = Math.imul(seed ^ (seed >>> 15), 1 | seed);
    t = (t + Math.imul(t ^ (t >>> 7), 61 | t)) ^ t;
    return ((t ^ (t >>> 14)) >>> 0) / 4294967296;
  };
}

function sampleTriangle(r, [a, b, c]) {
  let u = r(), v = r();
  if (u + v > 1) { u = 1 - u; v = 1 - v; }
  return a.map((x, i) => x + (b[i] - x) * u + (c[i] - x) * v);
}

const toLinear = (srgb) => (srgb / 255) ** 2.2; // COLOR_0 is linear in glTF

function scanPoints() {
  const r = rng(20240611), pos = [], col = [];
  const add = (p, rgb) => {
    pos.push(...p.map((v) => v + (r() - 0.5) * 0.02));
    const shade = 0.85 + r() * 0.3;
    col.push(...rgb.map((v) => toLinear(Math.min(255, v * shade))));
  };
  const roof = roofTriangles(), area = roof.map(([a, b, c]) => Math.hypot(...cross(sub(b, a), sub(c, a))) / 2);
  const total = area.reduce((s, v) => s + v, 0);
  roof.forEach((tri, i) => {
    for (let k = 0; k < Math.round((9000 * area[i]) / total); k++) {
      const p = sampleTriangle(r, tri);
      // Glazed imperial-yellow tiles, darker in the grooves between tile rows.
      const groove = Math.sin(p[0] * 9) > 0.6 ? 0.7 : 1;
      add(p, [222 * groove, 168 * groove, 52 * groove]);
    }
  });
  for (let k = 0; k < 3000; k++) {
    const along = r() * 2 - 1, z = r() * 3, side = r() < 0.5 ? -1 : 1;
    const p = r() < 0.7 ? [along * 9, side * 4, z] : [side * 9, along * 4, z];
    add(p, [150, 38, 32]); // vermilion walls
  }
  return { pos: new Float32Array(pos), col: new Float32Array(col) };
}

// ---------- binary glTF ----------

class BinBuilder {
  constructor() { this.parts = []; this.length = 0; this.bufferViews = []; this.accessors = []; }

  // Appends one attribute array as its own bufferView + accessor; returns the accessor index.
  attribute(array, type, withBounds) {
    const bytes = new Uint8Array(array.buffer, array.byteOffset, array.byteLength);
    this.bufferViews.push({ buffer: 0, byteOffset: this.length, byteLength: bytes.length, target: 34962 });
    this.parts.push(bytes);
    this.length += bytes.length;
    const pad = (4 - (this.length % 4)) % 4;
    if (pad) { this.parts.push(new Uint8Array(pad)); this.length += pad; }
    const accessor = { bufferView: this.bufferViews.length - 1, componentType: 5126, count: array.length / 3, type };
    if (withBounds) Object.assign(accessor, bounds(array));
    this.accessors.push(accessor);
    return this.accessors.length - 1;
  }

  bytes() { return Buffer.concat(this.parts.map((p) => Buffer.from(p.buffer, p.byteOffset, p.byteLength))); }
}

function bounds(xyz) {
  const min = [Infinity, Infinity, Infinity], max = [-Infinity, -Infinity, -Infinity];
  for (let i = 0; i < xyz.length; i++) {
    min[i % 3] = Math.min(min[i % 3], xyz[i]);
    max[i % 3] = Math.max(max[i % 3], xyz[i]);
  }
  // Accessor bounds must match the stored float32 values exactly.
  return { min: min.map(Math.fround), max: max.map(Math.fround) };
}

function meshPrimitive(bin, mesh, material) {
  return { attributes: { POSITION: bin.attribute(mesh.pos, 'VEC3', true), NORMAL: bin.attribute(mesh.nrm, 'VEC3', false) }, material };
}

function buildGltf() {
  const bin = new BinBuilder();
  const box = flatMesh(boxTriangles()), tetra = flatMesh(tetraTriangles());
  const boxPrim = (m) => meshPrimitive(bin, box, m), tetraPrim = (m) => meshPrimitive(bin, tetra, m);
  const meshes = [
    { name: 'box placed', primitives: [boxPrim(0)] },
    { name: 'tetra placed', primitives: [tetraPrim(0)] }, { name: 'tetra rejected', primitives: [tetraPrim(1)] },
  ];
  // Only the shape/status pairs the fixture uses get a mesh: an unused one would be a validator notice.
  const meshIndex = (c) => ({ 'box placed': 0, 'tetra placed': 1, 'tetra rejected': 2 })[`${c.shape} ${c.status}`];
  const componentNodes = COMPONENTS.map((c) => ({
    name: `${c.detection} ${c.code}`, mesh: meshIndex(c),
    matrix: placement(c.at, c.yaw, c.scale.map((s) => s ?? 0.5)), extras: extrasOf(c),
  }));
  const nodes = [
    { name: 'jishou', rotation: [-0.70710678, 0, 0, 0.70710678], children: [1],
      extras: { building: 'b07', name: '太和殿 Hall of Supreme Harmony', survey_offset: [500123.25, 3312456.5, 42.0], frame: 'local ENU metres, z up, minus survey_offset' } },
    { name: 'components', children: componentNodes.map((_, i) => 2 + i) },
    ...componentNodes,
  ];
  if (withRoofAndScan) {
    const scan = scanPoints();
    meshes.push({ name: 'roof', primitives: [meshPrimitive(bin, flatMesh(roofTriangles()), 2)] });
    meshes.push({ name: 'scan', primitives: [{ mode: 0,
      attributes: { POSITION: bin.attribute(scan.pos, 'VEC3', true), COLOR_0: bin.attribute(scan.col, 'VEC3', false) } }] });
    nodes.push({ name: 'roof', mesh: meshes.length - 2 }, { name: 'scan', mesh: meshes.length - 1 });
    nodes[0].children.push(nodes.length - 2, nodes.length - 1);
  }
  const pbr = (rgba, rough) => ({ baseColorFactor: rgba, metallicFactor: 0, roughnessFactor: rough });
  const json = {
    asset: { version: '2.0', generator: 'jishou tests/web/make_test_glb.mjs' },
    scene: 0, scenes: [{ name: 'roof', nodes: [0] }], nodes, meshes,
    materials: [
      { name: 'placed', pbrMetallicRoughness: pbr([0.03, 0.53, 0.1, 1], 0.6), doubleSided: true },
      { name: 'rejected', pbrMetallicRoughness: pbr([0.75, 0.06, 0.05, 1], 0.6), doubleSided: true },
      ...(withRoofAndScan ? [{ name: 'roof', pbrMetallicRoughness: pbr([0.3, 0.26, 0.2, 1], 0.9), doubleSided: true }] : []),
    ],
    accessors: bin.accessors, bufferViews: bin.bufferViews, buffers: [{ byteLength: bin.length }],
  };
  return { json, bin: bin.bytes() };
}

// GLB: 12-byte header, then a JSON chunk padded with spaces and a BIN chunk padded with zeros.
function glb({ json, bin }) {
  const chunk = (type, data, padByte) => {
    const padded = Buffer.alloc(Math.ceil(data.length / 4) * 4, padByte);
    data.copy(padded);
    const head = Buffer.alloc(8);
    head.writeUInt32LE(padded.length, 0);
    head.writeUInt32LE(type, 4);
    return Buffer.concat([head, padded]);
  };
  const body = Buffer.concat([chunk(0x4e4f534a, Buffer.from(JSON.stringify(json)), 0x20), chunk(0x004e4942, bin, 0)]);
  const header = Buffer.alloc(12);
  header.writeUInt32LE(0x46546c67, 0);
  header.writeUInt32LE(2, 4);
  header.writeUInt32LE(12 + body.length, 8);
  return Buffer.concat([header, body]);
}

writeFileSync(out, glb(buildGltf()));
console.log(`make_test_glb: ${out} (${COMPONENTS.length} components, ${COMPONENTS.filter((c) => c.status === 'rejected').length} rejected)`);
