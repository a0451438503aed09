// Trunk post_build hook (see Trunk.toml): readies the staged build for the
// service worker and the Content-Security-Policy in index.html.
//
// 1. Trunk 0.21 starts the wasm from an INLINE <script type="module">, which
//    the CSP (script-src 'self', no 'unsafe-inline') blocks. Its text moves to
//    a file init-<hash>.js and the tag becomes <script type="module" src=…>.
//    Any other inline script left in index.html fails the build: it would be
//    blocked in the browser, silently.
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
html = html.replace(/<script type="module"(\s+nonce="[^"]*")?>([\s\S]*?)<\/script>/g, (_all, _nonce, code) => {
  const name = `init-${sha256(code).slice(0, 16)}.js`;
  moved.push([join(dir, name), code]);
  return `<script type="module" src="${publicUrl}${name}"></script>`;
});
const leftInline = html.match(/<script(?![^>]*\bsrc=)[^>]*>/g);
if (leftInline) throw new Error(`index.html still has inline scripts the CSP blocks: ${leftInline.join(' ')}`);
for (const [path, text] of moved) await writeFile(path, text);
await writeFile(indexPath, html);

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
