#!/usr/bin/env node
// Checks an IFC4 file as jishou writes it (roof.ifc):  node tests/web/check_ifc.mjs FILE.ifc [EXPECT.json]
//
// (1) The STEP text itself, since web-ifc does not validate: header, printable ASCII only, every
//     entity line parses, its type is an IFC4 entity with that many attributes ('*' exactly at the
//     derived ones), every #ref exists, GlobalIds well formed and distinct. The attribute lists come
//     from web-ifc's own IFC4 schema tables (ToRawLineData), not from a table kept here.
// (2) The file loaded with web-ifc: entity counts by type, each component's Pset_JishouComponent,
//     each product's mesh bounding box (LoadAllGeometry) back in the file's z-up frame.
// (3) With EXPECT.json {"counts": {type: n}, "components": [{"detection", "bbox_min", "bbox_max",
//     "tolerance_m", "properties": {name: value}}], "crs": "EPSG:…" | null, and optionally
//     "offset": [x, y, z], "roof": {"bbox_min", "bbox_max", "tolerance_m"}, "building_name": text}:
//     those hold (names and strings as web-ifc decodes them from the file's escapes).
// Prints a JSON summary on stdout, each failure on stderr; exits 0 only when every check passes.
import fs from 'node:fs';
import { createRequire } from 'node:module';
import { fileURLToPath } from 'node:url';

const require = createRequire(import.meta.url);
const WEB_IFC_DIR = fileURLToPath(new URL('../../web/node_modules/web-ifc/', import.meta.url));
const W = require(WEB_IFC_DIR + 'web-ifc-api-node.js');

// Types whose counts the summary always reports.
const REPORTED_TYPES = ['IfcProject', 'IfcSite', 'IfcBuilding', 'IfcBuildingStorey', 'IfcRoof', 'IfcBuildingElementProxy',
  'IfcRepresentationMap', 'IfcMappedItem', 'IfcMapConversion', 'IfcProjectedCRS', 'IfcPropertySet'];
const COMPONENT_PSET = 'Pset_JishouComponent';
const SURVEY_PSET = 'Pset_JishouSurvey';
const GUID_RE = /^[0-3][0-9A-Za-z_$]{21}$/;
// Relative tolerance for numbers compared with EXPECT (they pass through text, not arithmetic).
const NUMBER_RTOL = 1e-9;
const EXPECT_KEYS = new Set(['counts', 'components', 'crs', 'offset', 'roof', 'building_name']);

const errors = [];
const fail = (msg) => errors.push(msg);

// ---------------------------------------------------------------- IFC4 schema from web-ifc

// The top-level items of an arrow function's returned array literal: "(i) => [a, f(b, c), d]".
function arrayItems(src) {
  const body = src.slice(src.indexOf('[') + 1, src.lastIndexOf(']'));
  const items = [];
  let depth = 0, start = 0;
  for (let k = 0; k < body.length; ++k) {
    const ch = body[k];
    if ('([{'.includes(ch)) ++depth;
    else if (')]}'.includes(ch)) --depth;
    else if (ch === ',' && depth === 0) { items.push(body.slice(start, k).trim()); start = k + 1; }
  }
  if (body.trim()) items.push(body.slice(start).trim());
  return items;
}

// UPPER-CASE type name → { name, attrs: [attribute name | null for a derived one] }.
function loadSchema() {
  const index = W.SchemaNames.findIndex((names) => names && names[0] === 'IFC4');
  const table = W.ToRawLineData[index];
  const schema = new Map();
  for (const [key, code] of Object.entries(W)) {
    if (!/^IFC[A-Z0-9]+$/.test(key) || typeof code !== 'number' || !table[code]) continue;
    const attrs = arrayItems(table[code].toString()).map((item) => {
      if (item === 'void 0') return null;  // derived in this subtype: written as '*'
      const m = item.match(/i\.([A-Za-z0-9_]+)/);
      return m ? m[1] : '?';
    });
    schema.set(key, { code, attrs });
  }
  return { index, schema };
}

// ---------------------------------------------------------------- STEP text

// Splits a section's text into statements at ';' outside strings and comments.
function statements(text) {
  const out = [];
  let cur = '', inStr = false;
  for (let k = 0; k < text.length; ++k) {
    const ch = text[k];
    if (!inStr && ch === '/' && text[k + 1] === '*') {
      const end = text.indexOf('*/', k + 2);
      k = end < 0 ? text.length : end + 1;
      continue;
    }
    if (ch === "'") inStr = !inStr;  // '' toggles twice
    if (ch === ';' && !inStr) { out.push(cur.trim()); cur = ''; } else cur += ch;
  }
  if (cur.trim()) out.push(cur.trim());
  return out;
}

// A recursive-descent reader of one STEP parameter list.
class ParamReader {
  constructor(s) { this.s = s; this.k = 0; }
  ws() { while (this.k < this.s.length && /\s/.test(this.s[this.k])) ++this.k; }
  error(msg) { throw new Error(`${msg} at column ${this.k + 1}`); }
  expect(ch) { this.ws(); if (this.s[this.k] !== ch) this.error(`expected '${ch}'`); ++this.k; }
  list() {
    this.expect('(');
    const items = [];
    this.ws();
    if (this.s[this.k] === ')') { ++this.k; return items; }
    for (;;) {
      items.push(this.param());
      this.ws();
      if (this.s[this.k] === ',') { ++this.k; continue; }
      this.expect(')');
      return items;
    }
  }
  param() {
    this.ws();
    const rest = this.s.slice(this.k);
    let m;
    if (rest[0] === '$') { ++this.k; return { k: 'null' }; }
    if (rest[0] === '*') { ++this.k; return { k: 'derived' }; }
    if (rest[0] === '(') return { k: 'list', v: this.list() };
    if ((m = rest.match(/^'((?:[^']|'')*)'/))) { this.k += m[0].length; return { k: 'str', v: m[1] }; }
    if ((m = rest.match(/^\.([A-Z_][A-Z0-9_]*)\./))) { this.k += m[0].length; return { k: 'enum', v: m[1] }; }
    if ((m = rest.match(/^#(\d+)/))) { this.k += m[0].length; return { k: 'ref', v: Number(m[1]) }; }
    if ((m = rest.match(/^"[0-3][0-9A-F]*"/))) { this.k += m[0].length; return { k: 'binary', v: m[0] }; }
    if ((m = rest.match(/^[+-]?\d+(\.\d*)?(E[+-]?\d+)?/))) {
      this.k += m[0].length;
      return { k: m[1] !== undefined ? 'real' : 'int', v: Number(m[0]), text: m[0] };
    }
    if ((m = rest.match(/^([A-Z][A-Z0-9_]*)\s*\(/))) {
      this.k += m[1].length;
      const inner = this.list();
      if (inner.length !== 1) this.error(`typed value ${m[1]} needs one parameter`);
      return { k: 'typed', type: m[1], v: inner[0] };
    }
    return this.error('unreadable parameter');
  }
}

// Checks a raw string's escapes: \\, \X2\(4 hex)+\X0\, \X4\(8 hex)+\X0\, \X\hh, \S\c, \P?\.
function checkEscapes(raw, where) {
  const re = /\\(\\|X2\\(?:[0-9A-F]{4})+\\X0\\|X4\\(?:[0-9A-F]{8})+\\X0\\|X\\[0-9A-F]{2}|S\\.|P[A-I]\\)/y;
  for (let k = 0; k < raw.length; ++k) {
    if (raw[k] !== '\\') continue;
    re.lastIndex = k;
    const m = re.exec(raw);
    if (!m) return fail(`${where}: bad escape in string at ...${raw.slice(k, k + 12)}`);
    k += m[0].length - 1;
  }
}

// Calls visit(param) for a parameter and everything nested in it.
function walk(p, visit) {
  visit(p);
  if (p.k === 'list') p.v.forEach((q) => walk(q, visit));
  if (p.k === 'typed') walk(p.v, visit);
}

function checkHeader(text) {
  if (!text.startsWith('ISO-10303-21;')) fail('file does not start with ISO-10303-21;');
  if (!/END-ISO-10303-21;\s*$/.test(text)) fail('file does not end with END-ISO-10303-21;');
  const bad = text.search(/[^\x20-\x7E\n\r\t]/);
  if (bad >= 0) fail(`byte ${bad}: a character outside printable ASCII (STEP needs \\X2\\ escapes)`);
  const header = text.match(/HEADER;([\s\S]*?)ENDSEC;/);
  if (!header) return fail('no HEADER section');
  for (const name of ['FILE_DESCRIPTION', 'FILE_NAME', 'FILE_SCHEMA'])
    if (!header[1].includes(name + '(')) fail(`header lacks ${name}`);
  const schema = header[1].match(/FILE_SCHEMA\s*\(\s*\(\s*'([^']*)'\s*\)\s*\)/);
  if (!schema || schema[1] !== 'IFC4') fail(`FILE_SCHEMA is not (('IFC4')): ${schema ? schema[1] : 'unreadable'}`);
}

// One entity against the schema: its attribute count, '*' placement, strings and GlobalId.
function checkEntity(id, type, args, schema, guids) {
  const def = schema.get(type);
  if (!def) return fail(`#${id}: ${type} is not an IFC4 entity`);
  if (args.length !== def.attrs.length)
    return fail(`#${id}: ${type} has ${args.length} attributes, IFC4 has ${def.attrs.length} (${def.attrs.map((a) => a ?? '*').join(', ')})`);
  def.attrs.forEach((name, k) => {
    if ((name === null) !== (args[k].k === 'derived'))
      fail(`#${id}: ${type} attribute ${k + 1} (${name ?? 'derived'}) ${name === null ? 'must be *' : 'must not be *'}`);
  });
  args.forEach((a) => walk(a, (p) => { if (p.k === 'str') checkEscapes(p.v, `#${id}`); }));
  if (def.attrs[0] !== 'GlobalId') return;
  const g = args[0].k === 'str' ? args[0].v : null;
  if (!g || !GUID_RE.test(g)) return fail(`#${id}: ${type} GlobalId ${g} is not a 22-character IFC GlobalId`);
  if (guids.has(g)) fail(`#${id}: GlobalId ${g} already used by #${guids.get(g)}`);
  guids.set(g, id);
}

// Parses and checks the whole text; returns { entities: Map id → {type, args}, countsByType }.
function checkStep(text, schema) {
  checkHeader(text);
  const data = text.match(/\nDATA;([\s\S]*?)\nENDSEC;/);
  const entities = new Map();
  if (!data) { fail('no DATA section'); return { entities }; }
  const guids = new Map();
  for (const st of statements(data[1])) {
    const m = st.match(/^#(\d+)\s*=\s*([A-Z][A-Z0-9_]*)\s*(\([\s\S]*\))$/);
    if (!m) { fail(`unreadable entity: ${st.slice(0, 80)}`); continue; }
    const id = Number(m[1]);
    let args;
    try {
      const r = new ParamReader(m[3]);
      args = r.list();
      r.ws();
      if (r.k !== r.s.length) r.error('text after the parameter list');
    } catch (e) { fail(`#${id}: ${e.message}`); continue; }
    if (entities.has(id)) fail(`#${id} defined twice`);
    entities.set(id, { type: m[2], args });
    checkEntity(id, m[2], args, schema, guids);
  }
  for (const [id, e] of entities)
    e.args.forEach((a) => walk(a, (p) => { if (p.k === 'ref' && !entities.has(p.v)) fail(`#${id}: dangling reference #${p.v}`); }));
  return { entities };
}

// ---------------------------------------------------------------- web-ifc model

// web-ifc turns IFC's z up into y up: (x, y, z)_ifc → (x, z, −y). This undoes it.
const toIfcFrame = (x, y, z) => [x, -z, y];

function applyMatrix(m, x, y, z) {  // column-major 4×4
  return [m[0] * x + m[4] * y + m[8] * z + m[12], m[1] * x + m[5] * y + m[9] * z + m[13], m[2] * x + m[6] * y + m[10] * z + m[14]];
}

// expressID of each product with geometry → its bounding box (IFC frame).
function productBoxes(api, model) {
  const boxes = new Map();
  const meshes = api.LoadAllGeometry(model);
  for (let i = 0; i < meshes.size(); ++i) {
    const fm = meshes.get(i);
    for (let j = 0; j < fm.geometries.size(); ++j) {
      const pg = fm.geometries.get(j);
      const g = api.GetGeometry(model, pg.geometryExpressID);
      const v = api.GetVertexArray(g.GetVertexData(), g.GetVertexDataSize());  // x y z nx ny nz per vertex
      const box = boxes.get(fm.expressID) ?? { min: [Infinity, Infinity, Infinity], max: [-Infinity, -Infinity, -Infinity] };
      for (let k = 0; k + 5 < v.length; k += 6) {
        const p = toIfcFrame(...applyMatrix(pg.flatTransformation, v[k], v[k + 1], v[k + 2]));
        for (let a = 0; a < 3; ++a) { box.min[a] = Math.min(box.min[a], p[a]); box.max[a] = Math.max(box.max[a], p[a]); }
      }
      boxes.set(fm.expressID, box);
      g.delete?.();
    }
  }
  return boxes;
}

const valueOf = (v) => (v === null || v === undefined ? null : typeof v === 'object' && 'value' in v ? v.value : v);

// objectID → { psetName: { property: value } } from every IfcRelDefinesByProperties.
function propertySets(api, model) {
  const out = new Map();
  const rels = api.GetLineIDsWithType(model, W.IFCRELDEFINESBYPROPERTIES);
  for (let i = 0; i < rels.size(); ++i) {
    const rel = api.GetLine(model, rels.get(i));
    const pset = api.GetLine(model, rel.RelatingPropertyDefinition.value);
    const props = {};
    for (const h of pset.HasProperties ?? []) {
      const p = api.GetLine(model, h.value);
      props[valueOf(p.Name)] = valueOf(p.NominalValue);
    }
    for (const o of rel.RelatedObjects) {
      const sets = out.get(o.value) ?? {};
      sets[valueOf(pset.Name)] = props;
      out.set(o.value, sets);
    }
  }
  return out;
}

function typeCount(api, model, type) {
  const code = W[type.toUpperCase()];
  if (typeof code !== 'number') { fail(`unknown IFC type ${type}`); return null; }
  return api.GetLineIDsWithType(model, code).size();
}

function readModel(api, model, stepEntities) {
  const counts = {};
  for (const t of REPORTED_TYPES) counts[t] = typeCount(api, model, t);
  for (const [t, n] of Object.entries(counts)) {  // web-ifc must see what the text holds
    const inText = [...stepEntities.values()].filter((e) => e.type === t.toUpperCase()).length;
    if (n !== inText) fail(`web-ifc sees ${n} ${t}, the text has ${inText}`);
  }
  const psets = propertySets(api, model);
  const boxes = productBoxes(api, model);
  const components = [];
  const ids = api.GetLineIDsWithType(model, W.IFCBUILDINGELEMENTPROXY);
  for (let i = 0; i < ids.size(); ++i) {
    const id = ids.get(i);
    const e = api.GetLine(model, id);
    const properties = psets.get(id)?.[COMPONENT_PSET] ?? null;
    if (!properties) fail(`#${id}: component without ${COMPONENT_PSET}`);
    const box = boxes.get(id);
    if (!box) fail(`#${id}: component without geometry`);
    components.push({ id, globalId: valueOf(e.GlobalId), name: valueOf(e.Name), detection: properties?.detection ?? valueOf(e.Tag),
      bbox_min: box?.min ?? null, bbox_max: box?.max ?? null, properties });
  }
  return { counts, components, psets, boxes };
}

// ---------------------------------------------------------------- expectations

function sameValue(got, want) {
  if (want === null) return got === null || got === undefined;
  if (typeof want === 'number') return typeof got === 'number' && Math.abs(got - want) <= NUMBER_RTOL * Math.max(1, Math.abs(want));
  return got === want;
}

function checkBox(what, got, want, tol) {
  if (!got.bbox_min) return fail(`${what}: no geometry to compare`);
  for (const key of ['bbox_min', 'bbox_max'])
    for (let a = 0; a < 3; ++a)
      if (!(Math.abs(got[key][a] - want[key][a]) <= tol))
        fail(`${what}: ${key}[${a}] is ${got[key][a]}, expected ${want[key][a]} ± ${tol}`);
}

function checkComponents(found, expected) {
  if (found.length !== expected.length) fail(`${found.length} components in the file, ${expected.length} expected`);
  for (const want of expected) {
    const got = found.find((c) => c.detection === want.detection);
    if (!got) { fail(`component ${want.detection}: not in the file`); continue; }
    if (want.bbox_min) checkBox(`component ${want.detection}`, got, want, want.tolerance_m ?? 1e-4);
    for (const [k, v] of Object.entries(want.properties ?? {}))
      if (!sameValue(got.properties?.[k], v))
        fail(`component ${want.detection}: property ${k} is ${JSON.stringify(got.properties?.[k])}, expected ${JSON.stringify(v)}`);
  }
}

// The crs: IfcProjectedCRS named so, the map conversion's target; null: neither entity.
function checkCrs(api, model, want) {
  const crsIds = api.GetLineIDsWithType(model, W.IFCPROJECTEDCRS);
  const convIds = api.GetLineIDsWithType(model, W.IFCMAPCONVERSION);
  if (want === null) {
    if (crsIds.size() || convIds.size()) fail('a crs is written where none was expected');
    return null;
  }
  if (crsIds.size() !== 1 || convIds.size() !== 1) { fail('expected one IfcProjectedCRS and one IfcMapConversion'); return null; }
  const crs = api.GetLine(model, crsIds.get(0));
  const conv = api.GetLine(model, convIds.get(0));
  if (valueOf(crs.Name) !== want) fail(`IfcProjectedCRS Name is ${valueOf(crs.Name)}, expected ${want}`);
  if (conv.TargetCRS?.value !== crsIds.get(0)) fail('IfcMapConversion TargetCRS is not the IfcProjectedCRS');
  return { conversion: conv, name: valueOf(crs.Name) };
}

function checkOffset(read, crs, want) {
  const survey = [...read.psets.values()].map((s) => s[SURVEY_PSET]).filter(Boolean);
  if (survey.length !== 1) return fail(`expected one ${SURVEY_PSET}, found ${survey.length}`);
  ['SurveyOffsetX', 'SurveyOffsetY', 'SurveyOffsetZ'].forEach((k, a) => {
    if (!sameValue(survey[0][k], want[a])) fail(`${SURVEY_PSET}.${k} is ${survey[0][k]}, expected ${want[a]}`);
  });
  if (!crs) return;
  ['Eastings', 'Northings', 'OrthogonalHeight'].forEach((k, a) => {
    if (!sameValue(valueOf(crs.conversion[k]), want[a])) fail(`IfcMapConversion.${k} is ${valueOf(crs.conversion[k])}, expected ${want[a]}`);
  });
}

function checkExpect(api, model, read, expect) {
  for (const k of Object.keys(expect)) if (!EXPECT_KEYS.has(k)) fail(`EXPECT has an unknown key ${k}`);
  for (const [type, n] of Object.entries(expect.counts ?? {})) {
    const got = read.counts[type] ?? typeCount(api, model, type);
    if (got !== n) fail(`count of ${type} is ${got}, expected ${n}`);
  }
  if (expect.components) checkComponents(read.components, expect.components);
  const crs = 'crs' in expect ? checkCrs(api, model, expect.crs) : null;
  if (expect.offset) checkOffset(read, crs, expect.offset);
  if ('building_name' in expect) {
    const ids = api.GetLineIDsWithType(model, W.IFCBUILDING);
    const name = ids.size() === 1 ? valueOf(api.GetLine(model, ids.get(0)).Name) : null;
    if (name !== expect.building_name) fail(`IfcBuilding Name is ${JSON.stringify(name)}, expected ${JSON.stringify(expect.building_name)}`);
  }
  if (expect.roof) {
    const roofs = api.GetLineIDsWithType(model, W.IFCROOF);
    const box = roofs.size() === 1 ? read.boxes.get(roofs.get(0)) : null;
    checkBox('roof', { bbox_min: box?.min, bbox_max: box?.max }, expect.roof, expect.roof.tolerance_m ?? 1e-4);
  }
}

// ---------------------------------------------------------------- main

async function main() {
  const [file, expectFile] = process.argv.slice(2);
  if (!file) { console.error('usage: node tests/web/check_ifc.mjs FILE.ifc [EXPECT.json]'); return 1; }
  const text = fs.readFileSync(file, 'latin1');
  const { schema } = loadSchema();
  const step = checkStep(text, schema);
  const api = new W.IfcAPI();
  api.SetWasmPath(WEB_IFC_DIR, true);
  await api.Init();
  api.SetLogLevel(W.LogLevel.LOG_LEVEL_OFF);
  const model = api.OpenModel(new Uint8Array(fs.readFileSync(file)), { COORDINATE_TO_ORIGIN: false });
  const schemaName = api.GetModelSchema(model);
  if (schemaName !== 'IFC4') fail(`web-ifc reads the schema as ${schemaName}`);
  const read = readModel(api, model, step.entities);
  if (expectFile) checkExpect(api, model, read, JSON.parse(fs.readFileSync(expectFile, 'utf8')));
  api.CloseModel(model);
  const summary = { ok: errors.length === 0, file, schema: schemaName, entities: step.entities.size, counts: read.counts,
    components: read.components.map(({ id, psets, ...c }) => c), errors: errors.length };
  console.log(JSON.stringify(summary, null, 1));
  for (const e of errors) console.error(e);
  return errors.length === 0 ? 0 : 1;
}

main().then((code) => process.exit(code), (e) => { console.error(e?.stack ?? String(e)); process.exit(1); });
