// node tests/web/check_gltf.mjs FILE.glb [EXPECT.json]
// Validates a GLB with the Khronos glTF-Validator (npm gltf-validator): exit 0 only with 0 errors
// and 0 warnings (infos and hints are printed). With EXPECT.json ({"components": n, "roof": bool,
// "scan": bool}) also checks what jishou's roof.glb must hold: the y-up root turn, the groups,
// the component nodes with their extras.
import { readFileSync } from 'node:fs';
import { createRequire } from 'node:module';

const require = createRequire(new URL('../../web/node_modules/', import.meta.url));
const validator = require('gltf-validator');

function glbJson(bytes) {
  const len = bytes.readUInt32LE(12);
  return JSON.parse(bytes.subarray(20, 20 + len).toString('utf8'));
}

function contentErrors(g, expect) {
  const errors = [];
  const root = g.nodes[g.scenes[g.scene].nodes[0]];
  const q = root.rotation || [];
  if (Math.abs(q[0] + Math.SQRT1_2) > 1e-6 || Math.abs(q[3] - Math.SQRT1_2) > 1e-6) errors.push('the root does not turn z up to y up');
  if (!root.extras || !Array.isArray(root.extras.survey_offset)) errors.push('the root has no survey_offset extras');
  const groups = Object.fromEntries((root.children || []).map((i) => [g.nodes[i].name, g.nodes[i]]));
  const comps = (groups.components && groups.components.children) || [];
  if (comps.length !== expect.components) errors.push(`components: ${comps.length}, expected ${expect.components}`);
  for (const i of comps) {
    const x = g.nodes[i].extras || {};
    for (const k of ['detection', 'code', 'status', 'rms_m', 'name_hanzi'])
      if (!(k in x)) errors.push(`node ${g.nodes[i].name}: extras lack ${k}`);
  }
  if ('roof' in expect && !!groups.roof !== expect.roof) errors.push(`roof group present: ${!!groups.roof}, expected ${expect.roof}`);
  if ('scan' in expect && !!groups.scan !== expect.scan) errors.push(`scan group present: ${!!groups.scan}, expected ${expect.scan}`);
  for (const m of g.meshes || [])
    for (const p of m.primitives)
      if (p.mode === 4 && !('NORMAL' in p.attributes)) errors.push(`mesh ${m.name}: triangles without normals`);
  return errors;
}

const [file, expectFile] = process.argv.slice(2);
if (!file) {
  console.error('usage: check_gltf.mjs FILE.glb [EXPECT.json]');
  process.exit(2);
}
const bytes = readFileSync(file);
const report = await validator.validateBytes(new Uint8Array(bytes), { uri: file, maxIssues: 200 });
const { numErrors, numWarnings, numInfos, numHints } = report.issues;
const errors = report.issues.messages.filter((m) => m.severity <= 1).map((m) => `${m.code} ${m.pointer || ''}: ${m.message}`);
if (expectFile) errors.push(...contentErrors(glbJson(bytes), JSON.parse(readFileSync(expectFile, 'utf8'))));
console.log(JSON.stringify({ file, numErrors, numWarnings, numInfos, numHints,
  infos: report.issues.messages.filter((m) => m.severity > 1).map((m) => m.code) }));
for (const e of errors) console.error(e);
process.exit(errors.length ? 1 : 0);
