// Trunk post_build hook (see Trunk.toml): readies the staged build for the
// service worker and the Content-Security-Policy in index.html.
//
// 1. Trunk 0.21 starts the wasm from an INLINE <script type="module">, which
//    the CSP (script-src 'self', no 'unsafe-inline') blocks. Its text moves to
//    a file init-<hash>.js and the tag becomes <script type="module" src=…>.
//    Any other inline script left in index.html fails the build: it would be
//    blocked in the browser, silently.
//    The page's module is also fetched only after the first paint, not
//    preloaded from <head>: the static first view in index.html is all a
//    phone needs to paint, and on a slow link the module's 0.4 MB would
//    otherwise share the bandwidth with the stylesheets that paint waits for.
//    A browser without WebAssembly SIMD gets a note saying so instead.
// 2. The staged sw.js gets the list of every file of the build and a VERSION
//    hashed from their contents (sw.js's own text included), so each build
//    that changes anything gets a new cache, and an unchanged one keeps it.
//
// Trunk runs it with TRUNK_STAGING_DIR (the build, before it moves to dist)
// and TRUNK_PUBLIC_URL set; `node www/precache.mjs DIR` also works by hand.
import { createHash } from 'node:crypto';
import { readdir, readFile, writeFile } from 'node:fs/promises';
import { join, relative, sep } from 'node:path';

const dir = process.env.TRUNK_STAGING_DIR ?? process.argv[2];
if (!dir) throw new Error('no build folder: set TRUNK_STAGING_DIR or pass it as the argument');
const publicUrl = process.env.TRUNK_PUBLIC_URL ?? '/';
const sha256 = (data) => createHash('sha256').update(data).digest('hex');

// ---- 1. the inline start-up script becomes a file
const indexPath = join(dir, 'index.html');
let html = await readFile(indexPath, 'utf8');
const moved = []; // [path, text] of each start-up script taken out
const deferred = []; // the files whose <head> preloads go
html = html.replace(/<script type="module"(\s+nonce="[^"]*")?>([\s\S]*?)<\/script>/g, (_all, _nonce, inline) => {
  const { code, files } = startAfterFirstPaint(inline);
  deferred.push(...files);
  const name = `init-${sha256(code).slice(0, 16)}.js`;
  moved.push([join(dir, name), code]);
  return `<script type="module" src="${publicUrl}${name}"></script>`;
});
for (const url of deferred) {
  const preload = new RegExp(`<link rel="(?:modulepreload|preload)" href="${url.replace(/[.*+?^${}()|[\]\\]/g, '\\$&')}"[^>]*>`);
  if (!preload.test(html)) throw new Error(`index.html has no preload of ${url} to remove`);
  html = html.replace(preload, '');
}
const leftInline = html.match(/<script(?![^>]*\bsrc=)[^>]*>/g);
if (leftInline) throw new Error(`index.html still has inline scripts the CSP blocks: ${leftInline.join(' ')}`);
for (const [path, text] of moved) await writeFile(path, text);
await writeFile(indexPath, html);

/**
 * Trunk's start-up script with its static import of the page's module made a
 * dynamic one, run once the browser is known to have WebAssembly SIMD and
 * the first contentful paint is done (or 2 s have passed, for a page opened
 * in the background); `files` are the module and its wasm, whose
 * <head> preloads go. Fails the build when Trunk's script no longer has the
 * shape this expects, rather than leaving the preloads in silently.
 */
function startAfterFirstPaint(code) {
  const staticImport = /^import init, \* as bindings from '([^']+)';$/m;
  const found = code.match(staticImport);
  if (!found) throw new Error(`Trunk's start-up script has no "import init, * as bindings from '…';" line:\n${code}`);
  const js = found[1];
  const wasm = code.match(/module_or_path: '([^']+)'/)?.[1];
  if (!wasm) throw new Error(`Trunk's start-up script names no wasm file (module_or_path):\n${code}`);
  const wait = [
    // Every wasm module of the app uses SIMD instructions: a browser without
    // them is told so, rather than left with the inert first view (the note
    // goes outside it, where screen readers announce it). The probe is the
    // smallest module that uses one (i8x16.splat, i8x16.popcnt).
    "if (typeof WebAssembly !== 'object' || !WebAssembly.validate(new Uint8Array([0, 97, 115, 109, 1, 0, 0, 0, 1, 5, 1, 96, 0, 1, 123, 3, 2, 1, 0, 10, 10, 1, 8, 0, 65, 0, 253, 15, 253, 98, 11]))) {",
    "  const note = document.createElement('p');",
    "  note.className = 'error';",
    "  note.setAttribute('role', 'alert');",
    "  note.dataset.testid = 'unsupported';",
    "  note.textContent = 'This browser cannot run LISE: it needs WebAssembly with SIMD (Chrome or Edge 91, Firefox 89, Safari 16.4 or later).';",
    "  const app = document.getElementById('app');",
    "  if (app) app.before(note); else document.body.prepend(note);",
    "  throw new Error('WebAssembly SIMD is not supported by this browser');",
    '}',
    'await new Promise((painted) => {',
    "  if (typeof PerformanceObserver === 'function' && PerformanceObserver.supportedEntryTypes?.includes('paint')) {",
    "    new PerformanceObserver((list, observer) => {",
    "      if (list.getEntriesByName('first-contentful-paint').length) { observer.disconnect(); setTimeout(painted, 0); }",
    "    }).observe({ type: 'paint', buffered: true });",
    '  }',
    '  setTimeout(painted, 2000);',
    '});',
    `const bindings = await import('${js}');`,
    'const init = bindings.default;',
  ].join('\n');
  return { code: code.replace(staticImport, wait), files: [js, wasm] };
}

// ---- 2. the precache list and version in sw.js
async function walk(d) {
  const out = [];
  for (const e of await readdir(d, { withFileTypes: true })) {
    if (e.name.startsWith('.')) continue; // Trunk's own scratch folders
    const p = join(d, e.name);
    if (e.isDirectory()) out.push(...(await walk(p)));
    else out.push(p);
  }
  return out;
}
const swPath = join(dir, 'sw.js');
const files = (await walk(dir)).filter((p) => p !== swPath).map((p) => relative(dir, p).split(sep).join('/')).sort();
const hash = createHash('sha256');
for (const f of [...files, 'sw.js']) hash.update(f).update('\0').update(await readFile(join(dir, f))).update('\0');
const version = hash.digest('hex').slice(0, 16);

let sw = await readFile(swPath, 'utf8');
const fill = (re, line) => {
  if (!re.test(sw)) throw new Error(`sw.js has no line matching ${re}`);
  sw = sw.replace(re, line);
};
fill(/^const VERSION = .*;$/m, `const VERSION = ${JSON.stringify(version)};`);
fill(/^const FILES = .*;$/m, `const FILES = ${JSON.stringify(files, null, 1).replace(/\n\s*/g, ' ')};`);
await writeFile(swPath, sw);
console.log(`[precache] sw.js: version ${version}, ${files.length} files`);
