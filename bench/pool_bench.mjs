// Times the app's own texture estimate in headless Chromium as the app runs
// it: the built analysis worker (dist/worker.js, `trunk build --release`)
// analyses a photo, starts a model and estimates the photo's scale from 50
// patches, on one worker and with its helper workers (src/app/worker/helpers.rs).
// The LISE half of "LISE against ONNX Runtime Web at its best thread count"
// (scripts/bench-browser.sh runs both).
//
//   node bench/pool_bench.mjs --dist DIST --photo PHOTO --model M.lise [--model M2.lise] \
//     [--workers 1,2] [--runs 10] [--out bench/out/pool.json]
//
// The page speaks the worker's protocol (src/app/protocol.rs) directly:
// "analyse" (the photo, as a File), "warm" (the model, on the CPU), then
// "estimate" `runs` times after two untimed ones (the first may find the
// helpers still starting, and V8 optimises the hot wasm functions during the
// first runs). Times: the worker's own clock (sampling, cutting, the network,
// the median) and the page's, from the message to the answer. Everything is
// served from 127.0.0.1; any other request fails the run.

import { createServer } from 'node:http';
import { mkdtempSync, readFileSync, writeFileSync, mkdirSync } from 'node:fs';
import { tmpdir, loadavg, cpus } from 'node:os';
import { basename, dirname, extname, join, resolve, sep } from 'node:path';
import { chromium } from 'playwright-core';

function option(name, fallback) {
  const i = process.argv.indexOf(`--${name}`);
  return i < 0 ? fallback : process.argv[i + 1];
}
function options(name) {
  return process.argv.flatMap((a, i) => (a === `--${name}` ? [process.argv[i + 1]] : []));
}
const dist = resolve(option('dist', 'bench/out/app'));
const photoFile = resolve(option('photo', ''));
const models = options('model').map((m) => resolve(m));
const workerCounts = option('workers', '1,2').split(',').map(Number);
const runs = Number(option('runs', '10'));
const outFile = resolve(option('out', 'bench/out/pool.json'));
if (!models.length || !(runs >= 1) || workerCounts.some((w) => !(w >= 1))) {
  throw new Error('usage: --dist DIST --photo PHOTO --model M.lise [--workers 1,2] [--runs N]');
}

// Runs in the browser. Query: model (URL), workers, runs. Leaves
// window.benchResult or window.benchError for the driver.
const PAGE = `<!doctype html><meta charset="utf-8"><title>LISE estimate bench</title>
<script type="module">
const q = new URLSearchParams(location.search);
const model = new URL(q.get('model'), location.href).href;
const workers = q.get('workers');
const runs = Number(q.get('runs'));
const median = (xs) => { const s = [...xs].sort((a, b) => a - b); const m = s.length >> 1; return s.length % 2 ? s[m] : (s[m - 1] + s[m]) / 2; };

const worker = new Worker('/worker.js', { type: 'module' });
let nextId = 1;
const waiting = new Map();
worker.onmessage = ({ data }) => {
  const w = waiting.get(data.id);
  if (!w) return;
  if (w.done.includes(data.kind)) { waiting.delete(data.id); w.ok(data); }
  else if (w.fail.includes(data.kind)) { waiting.delete(data.id); w.no(new Error(data.kind + ': ' + data.text)); }
};
worker.onerror = (e) => { for (const w of waiting.values()) w.no(new Error('worker: ' + e.message)); };
const ask = (msg, done, fail) => new Promise((ok, no) => {
  const id = nextId++;
  waiting.set(id, { ok, no, done, fail });
  worker.postMessage({ id, ...msg });
  return id;
});

async function bench() {
  const blob = await (await fetch('/photo')).blob();
  const file = new File([blob], 'photo.jpg', { type: blob.type });
  const photo = nextId;
  await ask({ kind: 'analyse', file }, ['done'], ['failed']);
  const warm = JSON.parse((await ask({ kind: 'warm', photo, model, prefer: 'cpu', workers }, ['warmed'], ['warm-failed'])).text);
  const estimate = async () => {
    const t0 = performance.now();
    const answer = await ask({ kind: 'estimate', photo, model, prefer: 'cpu', workers }, ['estimate-done'], ['estimate-failed']);
    const wall = performance.now() - t0;
    const e = JSON.parse(answer.text);
    return { wall_ms: wall, worker_ms: e.ms, workers: e.workers, patches: e.patches, px_per_mm: e.px_per_mm, backend: e.backend };
  };
  await estimate();
  await estimate();
  const timed = [];
  for (let k = 0; k < runs; k++) timed.push(await estimate());
  worker.terminate();
  return {
    warm, runs: timed,
    worker_ms: median(timed.map((t) => t.worker_ms)), wall_ms: median(timed.map((t) => t.wall_ms)),
    workers: timed[0].workers, patches: timed[0].patches, px_per_mm: timed.map((t) => t.px_per_mm),
    cores: navigator.hardwareConcurrency, memory_gib: navigator.deviceMemory ?? null,
  };
}
bench().then((r) => { window.benchResult = r; }, (e) => { window.benchError = String(e?.stack ?? e); });
</script>`;

const TYPES = { '.mjs': 'text/javascript', '.js': 'text/javascript', '.wasm': 'application/wasm', '.html': 'text/html', '.jpg': 'image/jpeg', '.png': 'image/png' };
const server = createServer((req, res) => {
  const path = decodeURIComponent(new URL(req.url, 'http://x').pathname);
  let file = null;
  if (path === '/photo') file = photoFile;
  else if (path.startsWith('/model/')) file = models.find((m) => basename(m) === path.slice('/model/'.length)) ?? null;
  else {
    file = resolve(dist, path.slice(1));
    if (!file.startsWith(dist + sep)) file = null;
  }
  if (path === '/') {
    res.writeHead(200, { 'Content-Type': 'text/html', 'Cache-Control': 'no-store' }).end(PAGE);
    return;
  }
  let body;
  try {
    body = readFileSync(file);
  } catch {
    res.writeHead(404).end();
    return;
  }
  res.writeHead(200, { 'Content-Type': TYPES[extname(file)] ?? 'application/octet-stream' }).end(body);
});
await new Promise((ok) => server.listen(0, '127.0.0.1', ok));
const origin = `http://127.0.0.1:${server.address().port}`;

const loadAtStart = loadavg()[0];
const context = await chromium.launchPersistentContext(mkdtempSync(join(tmpdir(), 'pool-bench-chromium-')), {
  executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
  headless: true,
  args: ['--headless=new', '--no-sandbox', '--no-first-run', '--disable-background-networking',
    '--disable-component-update', '--disable-sync', '--disable-quic'],
});
const foreign = [];
await context.route('**/*', (route) => {
  if (route.request().url().startsWith(origin + '/')) return route.continue();
  foreign.push(route.request().url());
  return route.abort();
});

const results = [];
try {
  for (const model of models) {
    for (const workers of workerCounts) {
      const page = await context.newPage();
      const logs = [];
      page.on('console', (m) => logs.push(m.text()));
      page.on('pageerror', (e) => logs.push(String(e)));
      await page.goto(`${origin}/?model=${encodeURIComponent('/model/' + basename(model))}&workers=${workers}&runs=${runs}`);
      await page.waitForFunction(() => window.benchResult || window.benchError, null, { timeout: 0, polling: 200 });
      const { benchResult: r, benchError: err } = await page.evaluate(() => ({ benchResult: window.benchResult, benchError: window.benchError }));
      await page.close();
      if (err) throw new Error(`${basename(model)}, ${workers} workers: ${err}\n${logs.join('\n')}`);
      const helpers = logs.filter((l) => /helper worker ready/.test(l));
      results.push({ model: basename(model), workers_asked: workers, ...r, helper_logs: helpers });
      console.error(`[pool] ${basename(model)}: ${r.workers} of ${workers} workers, ${r.patches} patches: worker ${r.worker_ms.toFixed(1)} ms, ` +
        `page ${r.wall_ms.toFixed(1)} ms (median of ${runs}) ${helpers.join('; ')}`);
    }
  }
} finally {
  await context.close();
  server.close();
}
if (foreign.length) throw new Error(`requests left this machine: ${foreign.join(', ')}`);
// Every count of workers must give the very same estimate of a photo.
for (const model of models) {
  const values = new Set(results.filter((r) => r.model === model.split(sep).pop()).flatMap((r) => r.px_per_mm));
  if (values.size !== 1) throw new Error(`${basename(model)}: the estimates differ by worker count: ${[...values].join(', ')}`);
}
const report = { cpus: cpus().length, cpu_model: cpus()[0]?.model, load_at_start: loadAtStart, load_at_end: loadavg()[0], photo: basename(photoFile), results };
mkdirSync(dirname(outFile), { recursive: true });
writeFileSync(outFile, JSON.stringify(report, null, 2) + '\n');
console.log(JSON.stringify(report));
