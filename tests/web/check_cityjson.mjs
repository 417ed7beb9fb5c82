// Checks a CityJSON 2.0 file: the official CityJSON 2.0.2 schema (ajv), then what the schema cannot
// express (indices in range, reciprocal parents/children, integer vertices, a usable transform), and
// optionally the counts and instance reference points of an expectation file.
//   node tests/web/check_cityjson.mjs FILE.city.json [EXPECT.json]
// EXPECT.json: {"buildings": n, "installations": n, "templates": n, "crs": "EPSG:n" | null,
//               "instances": [{"id": "...", "point": [x, y, z], "tolerance_m": t}]}  (all optional)
// Prints a JSON summary on stdout, every problem on stderr; exit 0 only when all checks pass
// (1: a check failed, 2: bad usage or an unreadable file).
// Schemas: $JISHOU_SHARED_DIR/data/cityjson-schemas-2.0.2, else ../shared beside the repository
// (found from this script's place, so it runs from any working directory).
import { readFileSync, readdirSync, existsSync } from 'node:fs';
import { createRequire } from 'node:module';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const repo = resolve(here, '..', '..');
// ajv lives in web/node_modules (scripts/setup.sh installs it there), not beside this script.
const require = createRequire(join(repo, 'web', 'package.json'));
const SCHEMA_FOLDER = 'cityjson-schemas-2.0.2';
const ROOT_SCHEMA = 'cityjson.schema.json';
const CRS_URL = 'https://www.opengis.net/def/crs/EPSG/0/';

function fail(code, message) {
  process.stderr.write(message + '\n');
  process.exit(code);
}

function readJson(path) {
  try {
    return JSON.parse(readFileSync(path, 'utf8'));
  } catch (e) {
    return fail(2, `${path}: ${e.message}`);
  }
}

function schemaDir() {
  const shared = process.env.JISHOU_SHARED_DIR || resolve(repo, '..', 'shared');
  const dir = join(shared, 'data', SCHEMA_FOLDER);
  if (!existsSync(join(dir, ROOT_SCHEMA))) fail(2, `${dir}: no ${ROOT_SCHEMA} (set JISHOU_SHARED_DIR to the shared folder)`);
  return dir;
}

// Every schema file of the folder, added by its $id so that relative $refs resolve. The *.min.*
// files are the same schemas in one file under the same $id: adding them too would clash.
function schemaValidator() {
  const dir = schemaDir();
  const files = readdirSync(dir).filter((f) => f.endsWith('.schema.json') && !f.includes('.min.')).sort();
  const schemas = files.map((f) => readJson(join(dir, f)));
  const root = schemas[files.indexOf(ROOT_SCHEMA)];
  const draft2020 = String(root.$schema || '').includes('2020-12');
  const Ajv = draft2020 ? require('ajv/dist/2020').default : require('ajv').default;
  const addFormats = require('ajv-formats').default;
  // strict off: the official schemas carry keywords ajv's strict mode rejects (e.g. bare "definitions" siblings).
  const ajv = new Ajv({ allErrors: true, strict: false });
  addFormats(ajv);
  for (const s of schemas) if (s !== root) ajv.addSchema(s);
  return ajv.compile(root);
}

// Every integer in a (nested) boundaries array.
function* indices(a) {
  if (Array.isArray(a)) for (const x of a) yield* indices(x);
  else yield a;
}

function countSurfaces(g) {
  return g.type === 'MultiSurface' || g.type === 'CompositeSurface' ? g.boundaries.length : null;
}

function checkGeometry(g, where, n, nTemplates, errors) {
  if (g.type === 'GeometryInstance') {
    if (!(g.template >= 0 && g.template < nTemplates)) errors.push(`${where}: template ${g.template} of ${nTemplates}`);
    if (!(g.boundaries?.[0] >= 0 && g.boundaries[0] < n)) errors.push(`${where}: reference point ${g.boundaries?.[0]} of ${n} vertices`);
    return;
  }
  for (const i of indices(g.boundaries ?? []))
    if (!(Number.isInteger(i) && i >= 0 && i < n)) errors.push(`${where}: vertex index ${i} of ${n}`);
  const surfaces = countSurfaces(g);
  if (g.semantics && surfaces !== null) {
    if (!Array.isArray(g.semantics.values) || g.semantics.values.length !== surfaces)
      errors.push(`${where}: semantics values for ${surfaces} surfaces`);
    for (const v of indices(g.semantics.values ?? []))
      if (v !== null && !(v >= 0 && v < g.semantics.surfaces.length)) errors.push(`${where}: semantic ${v} out of range`);
  }
}

function checkLinks(objects, errors) {
  for (const [id, o] of Object.entries(objects)) {
    for (const c of o.children ?? []) {
      if (!(c in objects)) errors.push(`${id}: child '${c}' is no city object`);
      else if (!(objects[c].parents ?? []).includes(id)) errors.push(`${id}: child '${c}' does not name it as parent`);
    }
    for (const p of o.parents ?? []) {
      if (!(p in objects)) errors.push(`${id}: parent '${p}' is no city object`);
      else if (!(objects[p].children ?? []).includes(id)) errors.push(`${id}: parent '${p}' does not list it as child`);
    }
  }
}

// What the schema cannot say; appends to errors.
function checkStructure(doc, errors) {
  const t = doc.transform;
  if (!t || !Array.isArray(t.scale) || !t.scale.every((s) => typeof s === 'number' && s > 0))
    errors.push('transform: missing, or a scale that is not > 0');
  const verts = Array.isArray(doc.vertices) ? doc.vertices : [];
  verts.forEach((v, i) => {
    if (!Array.isArray(v) || !v.every(Number.isInteger)) errors.push(`vertices[${i}]: not integers`);
  });
  const gt = doc['geometry-templates'] ?? { templates: [], 'vertices-templates': [] };
  const nt = gt.templates?.length ?? 0;
  const ntv = gt['vertices-templates']?.length ?? 0;
  (gt.templates ?? []).forEach((g, i) => checkGeometry(g, `template ${i}`, ntv, 0, errors));
  const objects = doc.CityObjects && typeof doc.CityObjects === 'object' ? doc.CityObjects : {};
  for (const [id, o] of Object.entries(objects))
    (o.geometry ?? []).forEach((g, i) => checkGeometry(g, `${id} geometry ${i}`, verts.length, nt, errors));
  checkLinks(objects, errors);
}

function decode(doc, i) {
  const v = doc.vertices[i];
  return v.map((x, k) => x * doc.transform.scale[k] + doc.transform.translate[k]);
}

function summary(doc) {
  const objects = Object.values(doc.CityObjects ?? {});
  const ref = doc.metadata?.referenceSystem;
  return {
    buildings: objects.filter((o) => o.type === 'Building').length,
    installations: objects.filter((o) => o.type === 'BuildingInstallation').length,
    templates: doc['geometry-templates']?.templates?.length ?? 0,
    vertices: doc.vertices?.length ?? 0,
    crs: ref && ref.startsWith(CRS_URL) ? 'EPSG:' + ref.slice(CRS_URL.length) : ref ?? null,
  };
}

function checkInstance(doc, want, errors) {
  const o = doc.CityObjects?.[want.id];
  const g = (o?.geometry ?? []).find((x) => x.type === 'GeometryInstance');
  if (!g) return errors.push(`expect: ${want.id}: no GeometryInstance`);
  if (!(g.boundaries?.[0] < (doc.vertices?.length ?? 0))) return undefined;  // reported by checkStructure
  const p = decode(doc, g.boundaries[0]);
  const d = Math.hypot(...p.map((x, k) => x - want.point[k]));
  if (!(d <= want.tolerance_m)) errors.push(`expect: ${want.id}: reference point [${p}] is ${d} m from [${want.point}] (tolerance ${want.tolerance_m})`);
  return undefined;
}

function checkExpect(doc, got, expect, errors) {
  for (const k of ['buildings', 'installations', 'templates', 'crs'])
    if (k in expect && expect[k] !== got[k]) errors.push(`expect: ${k} ${JSON.stringify(got[k])}, want ${JSON.stringify(expect[k])}`);
  for (const want of expect.instances ?? []) checkInstance(doc, want, errors);
}

// ajv reports every failed branch of a oneOf (one per city object type): the distinct messages,
// the oneOf verdicts first (they name the object), at most MAX_SCHEMA_ERRORS of them.
const MAX_SCHEMA_ERRORS = 12;
function schemaErrors(list) {
  const lines = [...new Set(list.map((e) => `schema: ${e.instancePath || '/'} ${e.message} (${e.schemaPath})`))];
  const key = (l) => (l.includes('oneOf') ? 0 : 1);
  lines.sort((a, b) => key(a) - key(b));
  const kept = lines.slice(0, MAX_SCHEMA_ERRORS);
  if (lines.length > kept.length) kept.push(`schema: … and ${lines.length - kept.length} more`);
  return kept;
}

function main() {
  const [file, expectFile] = process.argv.slice(2);
  if (!file) fail(2, 'usage: node tests/web/check_cityjson.mjs FILE.city.json [EXPECT.json]');
  const doc = readJson(file);
  const validate = schemaValidator();
  const errors = [];
  const schemaOk = validate(doc);
  if (!schemaOk) errors.push(...schemaErrors(validate.errors));
  checkStructure(doc, errors);
  const got = summary(doc);
  if (expectFile) checkExpect(doc, got, readJson(expectFile), errors);
  for (const e of errors) process.stderr.write(e + '\n');
  process.stdout.write(JSON.stringify({ file, schema: schemaOk ? 'ok' : 'invalid', ...got, errors: errors.length }) + '\n');
  process.exit(errors.length === 0 ? 0 : 1);
}

main();
