// Fills web/viewer.html the way jishou's C++ run does, so the viewer can be tested without it.
//   node fill_viewer.mjs ROOF.glb OUT.html "Title" [TEMPLATE.html] [BUNDLE.js]
// Template and bundle default to web/viewer.html and web/dist/viewer.js (scripts/build_web.sh).
// The rules, kept simple so the C++ port is a few lines:
//   {{TITLE}}      -> the title, HTML-escaped (& < > " ')
//   {{BUNDLE}}     -> the bundle with every "</script" replaced by "<\/script" (case-insensitive),
//                     so it cannot end its <script> element early; "<\/" means the same in JS strings
//   {{GLB_BASE64}} -> the GLB bytes, standard base64, no line breaks
// Each placeholder occurs exactly once. Substitution is one left-to-right pass over the template: inserted text is never scanned again,
// so a placeholder spelled inside the bundle or the title stays literal.
import { readFileSync, writeFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const web = join(dirname(fileURLToPath(import.meta.url)), '..', '..', 'web');
const [glbPath, outPath, title, templatePath = join(web, 'viewer.html'), bundlePath = join(web, 'dist', 'viewer.js')] = process.argv.slice(2);
if (!glbPath || !outPath || title === undefined) {
  console.error('usage: node fill_viewer.mjs ROOF.glb OUT.html "Title" [TEMPLATE.html] [BUNDLE.js]');
  process.exit(2);
}

const escapeHtml = (s) => s.replace(/[&<>"']/g, (c) => ({ '&': '&amp;', '<': '&lt;', '>': '&gt;', '"': '&quot;', "'": '&#39;' })[c]);
const escapeScript = (s) => s.replace(/<\/script/gi, (m) => `<\\/${m.slice(2)}`);

const values = {
  TITLE: escapeHtml(title),
  BUNDLE: escapeScript(readFileSync(bundlePath, 'utf8')),
  GLB_BASE64: readFileSync(glbPath).toString('base64'),
};

const template = readFileSync(templatePath, 'utf8');
// Each placeholder must occur exactly once, as the C++ filler (scheduler/export_viewer.cpp) demands.
for (const key of Object.keys(values)) {
  const n = template.split(`{{${key}}}`).length - 1;
  if (n !== 1) {
    console.error(`fill_viewer: ${templatePath} has ${n} {{${key}}}, needs exactly one`);
    process.exit(1);
  }
}
const filled = template.replace(/\{\{(TITLE|BUNDLE|GLB_BASE64)\}\}/g, (_, key) => values[key]);
writeFileSync(outPath, filled);
console.log(`fill_viewer: ${outPath} (${filled.length} bytes)`);
