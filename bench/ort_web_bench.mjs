// Times the scale network under ONNX Runtime Web (wasm execution provider)
// in headless Chromium: the ORT half of "Burn in wasm vs ORT Web wasm".
//
//   bench/.venv-torch/bin/python bench/export_onnx.py --width 0.35 --input-px 128
//   node bench/ort_web_bench.mjs --onnx bench/out/scale-net-w0.35-128.onnx
//
// Options: --onnx PATH, --runs N (batch-1 runs; fewer for the bigger cases),
// --threads 1,2, --out PATH (default bench/out/ort-web.json). Prints one JSON
// object and writes the same to --out.
//
// Everything is served from this machine (127.0.0.1): the page, the ONNX file
// and node_modules/onnxruntime-web/dist; any other request fails the run.
// COOP/COEP headers make the page cross-origin isolated, which ORT needs for
// SharedArrayBuffer and so for more than one thread.

import { createServer } from 'node:http';
import { mkdtempSync, readFileSync, rmSync, statSync, writeFileSync, mkdirSync } from 'node:fs';
import { tmpdir, loadavg, cpus } from 'node:os';
import { basename, dirname, extname, join, resolve, sep } from 'node:path';
import { fileURLToPath } from 'node:url';
import { chromium } from 'playwright-core';

const root = resolve(dirname(fileURLToPath(import.meta.url)), '..');
const ortDist = join(root, 'node_modules/onnxruntime-web/dist');

// ------------------------------------------------------------------ options

function option(name, fallback) {
  const i = process.argv.indexOf(`--${name}`);
  return i < 0 ? fallback : process.argv[i + 1];
}
const onnxFile = resolve(option('onnx', 'bench/out/scale-net-w0.35-128.onnx'));
const runs = Number(option('runs', '30'));
const threadCounts = option('threads', '1,2').split(',').map(Number);
const outFile = resolve(option('out', 'bench/out/ort-web.json'));
if (!(runs >= 1) || threadCounts.some((t) => !(t >= 1))) throw new Error('--runs and --threads must be positive');

// The input size and width come from the file name export_onnx.py gives
// ("scale-net-w<width>-<px>.onnx"); the input size is also read from the
// model's input shape in the page, which is what the timing uses.
const named = basename(onnxFile).match(/-w([\d.]+)-(\d+)\.onnx$/);
const ortVersion = JSON.parse(readFileSync(join(root, 'node_modules/onnxruntime-web/package.json'))).version;

// ------------------------------------------------------------------ the page

// Runs in the browser. Query: threads, runs. Leaves window.benchResult or
// window.benchError for the driver.
const PAGE = `<!doctype html><meta charset="utf-8"><title>ORT Web bench</title>
<script type="module">
import * as ort from '/ort/ort.wasm.min.mjs';

const q = new URLSearchParams(location.search);
const threads = Number(q.get('threads'));
const runs = Number(q.get('runs'));

const median = (xs) => { const s = [...xs].sort((a, b) => a - b); const m = s.length >> 1; return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2; };

// Times \`body\` (async) \`n\` times after \`warmup\` untimed runs lasting at
// least \`warmupMs\`; median ms. The time floor is for V8, which compiles hot
// wasm functions again, optimised, on background threads during the first
// runs: on 2 cores that work would land in the timed batch-1 runs.
async function time(warmup, n, body, warmupMs = 0) {
  const start = performance.now();
  for (let i = 0; i < warmup || performance.now() - start < warmupMs; i++) await body();
  const ms = [];
  for (let i = 0; i < n; i++) { const t0 = performance.now(); await body(); ms.push(performance.now() - t0); }
  return { ms: median(ms), runs: n, min_ms: Math.min(...ms), max_ms: Math.max(...ms) };
}

async function bench() {
  // More than one thread needs SharedArrayBuffer, which needs isolation;
  // ORT would quietly fall back to one thread without it.
  if (threads > 1 && !crossOriginIsolated) throw new Error(threads + ' threads asked but the page is not crossOriginIsolated');
  ort.env.wasm.wasmPaths = '/ort/';  // local files only, no CDN
  ort.env.wasm.numThreads = threads;
  ort.env.wasm.simd = true;
  ort.env.wasm.proxy = false;  // run on the page's thread, as the Burn app does

  const session = await ort.InferenceSession.create('/model.onnx', {
    executionProviders: ['wasm'],
    graphOptimizationLevel: 'all',
  });
  const input = session.inputNames[0];
  const output = session.outputNames[0];
  const px = session.inputMetadata?.[0]?.shape?.[3];
  if (!(px > 0)) throw new Error('cannot read the input size from the model');
  const patch = px * px;

  const uniform = (n) => { const a = new Float32Array(n); for (let i = 0; i < n; i++) a[i] = Math.random() * 2 - 1; return a; };
  const tensor = (data, batch) => new ort.Tensor('float32', data, [batch, 1, px, px]);
  const run = async (t) => { const out = await session.run({ [input]: t }); const y = out[output].data; out[output].dispose?.(); return y; };

  const results = [];
  const b1 = tensor(uniform(patch), 1);
  results.push({ case: 'patch-b1', ...(await time(10, runs, () => run(b1), 3000)) });

  const b16 = tensor(uniform(16 * patch), 16);
  const fewer = Math.max(3, Math.ceil(runs / 5));
  const b16t = await time(2, fewer, () => run(b16));
  results.push({ case: 'batch-16', ...b16t, ms_per_patch: b16t.ms / 16 });

  // A photo: 50 grayscale patches (8-bit, as cut from an image) scaled to
  // [-1, 1] and run in batches of 16, 16, 16, 2; building the tensors counts.
  const patches = Array.from({ length: 50 }, () => Uint8Array.from({ length: patch }, () => Math.floor(Math.random() * 256)));
  const photo = async () => {
    const scales = [];
    for (let start = 0; start < patches.length; start += 16) {
      const batch = Math.min(16, patches.length - start);
      const data = new Float32Array(batch * patch);
      for (let b = 0; b < batch; b++) {
        const p = patches[start + b];
        for (let i = 0; i < patch; i++) data[b * patch + i] = p[i] / 127.5 - 1;
      }
      scales.push(...(await run(tensor(data, batch))));
    }
    if (scales.length !== 50 || !scales.every(Number.isFinite)) throw new Error('bad outputs: ' + scales.length);
    return scales;
  };
  results.push({ case: 'photo-50', ...(await time(1, Math.max(5, Math.ceil(runs / 6)), photo)), batches: [16, 16, 16, 2] });

  await session.release();
  // The user agent string gives only the major version (156.0.0.0).
  const brands = (await navigator.userAgentData?.getHighEntropyValues(['fullVersionList']))?.fullVersionList ?? [];
  const chromium = brands.find((b) => /Chrom/.test(b.brand))?.version;
  return { chromium, threads, cross_origin_isolated: crossOriginIsolated, input_px: px, ort_version: ort.env.versions?.web, user_agent: navigator.userAgent, results };
}

bench().then((r) => { window.benchResult = r; }, (e) => { window.benchError = String(e?.stack ?? e); });
</script>`;

// ------------------------------------------------------------------ server

const TYPES = { '.mjs': 'text/javascript', '.js': 'text/javascript', '.wasm': 'application/wasm', '.onnx': 'application/octet-stream', '.html': 'text/html' };
const served = new Set();

const server = createServer((req, res) => {
  const path = decodeURIComponent(new URL(req.url, 'http://x').pathname);
  let file = null;
  if (path === '/model.onnx') file = onnxFile;
  else if (path.startsWith('/ort/')) {
    file = resolve(ortDist, path.slice('/ort/'.length));
    if (!file.startsWith(ortDist + sep)) file = null;  // no ../ out of dist
  }
  const headers = {
    'Cross-Origin-Opener-Policy': 'same-origin',
    'Cross-Origin-Embedder-Policy': 'require-corp',
    'Cache-Control': 'no-store',
  };
  if (path === '/') {
    res.writeHead(200, { ...headers, 'Content-Type': 'text/html' }).end(PAGE);
    return;
  }
  let body;
  try {
    body = readFileSync(file);
  } catch {
    res.writeHead(404, headers).end();
    return;
  }
  served.add(path);
  res.writeHead(200, { ...headers, 'Content-Type': TYPES[extname(file)] ?? 'application/octet-stream' }).end(body);
});
await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
const origin = `http://127.0.0.1:${server.address().port}`;

// ------------------------------------------------------------------ browser

statSync(onnxFile);  // fail early, with the path, if the model is missing
const loadAtStart = loadavg()[0];  // other work on the machine skews the timings: recorded
const userDataDir = mkdtempSync(join(tmpdir(), 'ort-bench-chromium-'));
const context = await chromium.launchPersistentContext(userDataDir, {
  executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
  headless: true,
  args: ['--headless=new', '--no-sandbox', '--no-first-run', '--disable-background-networking',
    '--disable-component-update', '--disable-sync', '--disable-quic'],
});
const foreign = [];
await context.route('**/*', (route) => {
  // Nothing may come from outside: a CDN fetch would time something else.
  if (route.request().url().startsWith(origin + '/')) return route.continue();
  foreign.push(route.request().url());
  return route.abort();
});

let report;
try {
  const results = [];
  let page0;  // what the first page saw: versions, input size
  for (const threads of threadCounts) {
    const page = await context.newPage();  // a fresh page: ORT's wasm is set up once per page
    const logs = [];
    page.on('console', (m) => logs.push(m.text()));
    page.on('pageerror', (e) => logs.push(String(e)));
    await page.goto(`${origin}/?threads=${threads}&runs=${runs}`);
    await page.waitForFunction(() => window.benchResult || window.benchError, null, { timeout: 0, polling: 200 });
    const { benchResult: r, benchError: err } = await page.evaluate(() => ({ benchResult: window.benchResult, benchError: window.benchError }));
    await page.close();
    if (err) throw new Error(`page (threads ${threads}): ${err}\n${logs.join('\n')}`);
    if (threads > 1 && !r.cross_origin_isolated) throw new Error('page not crossOriginIsolated');
    page0 ??= r;
    for (const row of r.results) results.push({ threads, ...row, ms: round(row.ms), min_ms: round(row.min_ms), max_ms: round(row.max_ms), ...(row.ms_per_patch ? { ms_per_patch: round(row.ms_per_patch) } : {}) });
    if (named && Number(named[2]) !== r.input_px) throw new Error(`file name says ${named[2]} px, model input is ${r.input_px} px`);
  }
  if (foreign.length) throw new Error(`requests outside 127.0.0.1: ${foreign.join(', ')}`);
  if (![...served].some((p) => p.endsWith('.wasm'))) throw new Error('no .wasm file was served: ORT did not load the local runtime');
  report = {
    ort_version: page0.ort_version ?? ortVersion,
    // A persistent context has no Browser object to ask: the page says it.
    chromium_version: page0.chromium ?? page0.user_agent,
    model: { width: named ? Number(named[1]) : null, input_px: page0.input_px, file: onnxFile.startsWith(root + sep) ? onnxFile.slice(root.length + 1) : onnxFile },
    execution_provider: 'wasm (SIMD, ort.wasm.min.mjs)',
    ort_files: [...served].filter((p) => p.startsWith('/ort/')).sort(),
    machine: { cpus: cpus().length, cpu: cpus()[0]?.model, loadavg_1m_at_start: round(loadAtStart), loadavg_1m_at_end: round(loadavg()[0]) },
    results,
  };
} finally {
  await context.close();
  server.close();
  rmSync(userDataDir, { recursive: true, force: true });
}

function round(x) {
  return Math.round(x * 100) / 100;
}

const json = JSON.stringify(report, null, 2);
mkdirSync(dirname(outFile), { recursive: true });
writeFileSync(outFile, json + '\n');
console.log(json);
