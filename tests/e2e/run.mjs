// End-to-end tests of the built web app in headless Chromium (playwright-core).
//
//   node tests/e2e/run.mjs --dist DIR --fixtures DIR --lise BIN [--screenshots DIR] [--report FILE] [--only REGEX]
//
// The fixtures folder holds synthetic photos made by `lise synth` (scripts/e2e.sh
// makes them): marker/ (one marker, 1600×1200), big/ (20 MP), blank/ (no marker), site/ and
// site-blank/ (three photos with a marker and one without of one structure),
// each an image with its ground-truth JSON beside it. BIN is the native `lise`,
// which reads a model file the app exported. Prints one line per test
// and closes with "N passed, N failed"; exits non-zero if any failed.
import { chromium } from 'playwright-core';
import { mkdir, readdir, readFile, writeFile } from 'node:fs/promises';
import { join, resolve } from 'node:path';
import { execFile } from 'node:child_process';
import { promisify } from 'node:util';
import { tmpdir } from 'node:os';
import { startServer } from './server.mjs';
import { pwaTests } from './pwa.mjs';

const args = Object.fromEntries(
  process.argv.slice(2).reduce((acc, a, i, all) => (a.startsWith('--') ? [...acc, [a.slice(2), all[i + 1]]] : acc), []),
);
const dist = resolve(args.dist ?? 'dist');
const fixtures = resolve(args.fixtures ?? 'target/e2e/fixtures');
const shots = args.screenshots ? resolve(args.screenshots) : null;
const reportFile = args.report ? resolve(args.report) : null;
const liseBin = args.lise ? resolve(args.lise) : null;
// --only REGEX: run just the tests whose names match.
const only = args.only ? new RegExp(args.only) : null;

const CHROMIUM_ARGS = [
  '--no-sandbox', '--no-first-run', '--disable-background-networking', '--disable-component-update',
  '--disable-sync', '--disable-quic',
  // A real WebGPU adapter (SwiftShader) without a GPU, so the WebGPU path runs.
  '--enable-unsafe-webgpu',
];
const report = {};

// ---------------------------------------------------------------- fixtures

/** The first image in `dir` and its ground truth. */
async function fixture(name) {
  const dir = join(fixtures, name);
  const image = await findImage(dir);
  const truth = JSON.parse(await readFile(image.replace(/\.(jpe?g|png)$/i, '.json'), 'utf8'));
  return { image, truth, bytes: await readFile(image) };
}

async function findImage(dir) {
  for (const entry of await readdir(dir, { withFileTypes: true })) {
    const p = join(dir, entry.name);
    if (entry.isDirectory()) {
      const found = await findImage(p).catch(() => null);
      if (found) return found;
    } else if (/\.(jpe?g|png)$/i.test(entry.name)) {
      return p;
    }
  }
  throw new Error(`no image under ${dir}`);
}

/** The px/mm a perfect reading of the truth's first real marker gives. */
function expectedScale(truth) {
  const m = truth.markers.find((k) => !k.decoy);
  const c = m.corners;
  let sum = 0;
  for (let i = 0; i < 4; i++) sum += Math.hypot(c[(i + 1) % 4][0] - c[i][0], c[(i + 1) % 4][1] - c[i][1]);
  return { marker: m, pxPerMm: sum / 4 / m.side_mm };
}

/** The same JPEG with an EXIF block saying "rotate 90° clockwise to display" (orientation 6). */
function withExifOrientation6(jpeg) {
  if (jpeg[0] !== 0xff || jpeg[1] !== 0xd8) throw new Error('not a JPEG');
  const tiff = Buffer.from([
    0x4d, 0x4d, 0x00, 0x2a, 0x00, 0x00, 0x00, 0x08, // big-endian TIFF header, IFD at 8
    0x00, 0x01, // one entry
    0x01, 0x12, 0x00, 0x03, 0x00, 0x00, 0x00, 0x01, 0x00, 0x06, 0x00, 0x00, // Orientation = 6
    0x00, 0x00, 0x00, 0x00, // no next IFD
  ]);
  const payload = Buffer.concat([Buffer.from('Exif\0\0', 'latin1'), tiff]);
  const len = payload.length + 2;
  const app1 = Buffer.concat([Buffer.from([0xff, 0xe1, len >> 8, len & 0xff]), payload]);
  return Buffer.concat([jpeg.subarray(0, 2), app1, jpeg.subarray(2)]);
}

// ---------------------------------------------------------------- harness

const tests = [];
const test = (name, fn) => tests.push({ name, fn });
function assert(cond, message) {
  if (!cond) throw new Error(message);
}
const near = (got, want, rel) => Math.abs(got - want) <= rel * Math.abs(want);

/** Photo pixel (x, y) on the surface, in mm, through a ground truth's plane mm → photo px homography. */
function onSurface(truth, x, y) {
  const [a, b, c, d, e, f, g, h, i] = truth.homography;
  const inv = [e * i - f * h, c * h - b * i, b * f - c * e, f * g - d * i, a * i - c * g, c * d - a * f, d * h - e * g, b * g - a * h, a * e - b * d];
  const w = inv[6] * x + inv[7] * y + inv[8];
  return [(inv[0] * x + inv[1] * y + inv[2]) / w, (inv[3] * x + inv[4] * y + inv[5]) / w];
}

async function openApp(context, url) {
  const page = await context.newPage();
  const errors = [];
  page.on('pageerror', (e) => errors.push(String(e)));
  page.on('console', (m) => { if (m.type() === 'error') errors.push(m.text()); });
  // Longest main-thread stalls: Long Tasks, and the largest gap between frames.
  await page.addInitScript(() => {
    const s = { longTask: 0, frameGap: 0, last: performance.now() };
    s.reset = () => { s.longTask = 0; s.frameGap = 0; s.last = performance.now(); };
    try {
      new PerformanceObserver((list) => {
        for (const e of list.getEntries()) s.longTask = Math.max(s.longTask, e.duration);
      }).observe({ type: 'longtask', buffered: true });
    } catch { /* no Long Tasks API */ }
    const tick = (now) => { s.frameGap = Math.max(s.frameGap, now - s.last); s.last = now; requestAnimationFrame(tick); };
    requestAnimationFrame(tick);
    window.__stalls = s;
  });
  await page.goto(url);
  await page.getByTestId('photo-input').waitFor({ state: 'attached' });
  return { page, errors };
}

async function upload(page, name, mimeType, buffer, testid = 'photo-input') {
  await page.getByTestId(testid).setInputFiles({ name, mimeType, buffer });
}

async function scaleValue(page) {
  const text = await page.getByTestId('scale-value').textContent();
  const v = parseFloat(text.replace(/[^0-9.eE+-]+/g, ' ').trim().split(/\s+/)[0]);
  assert(Number.isFinite(v), `scale-value has no number: "${text}"`);
  return v;
}

/** Waits until the analysis of the current photo is over (status cleared). */
async function settled(page, timeout = 60_000) {
  await page.waitForFunction(() => {
    const s = document.querySelector('[data-testid="status"]');
    return s && s.textContent.trim() === '';
  }, null, { timeout });
}

// ---------------------------------------------------------------- tests

test('a photo with a marker gives the ground-truth px/mm (within 0.5 %), outlined, from the worker', async ({ context, url }) => {
  const { page, errors } = await openApp(context, url);
  const { image, truth, bytes } = await fixture('marker');
  const { marker, pxPerMm } = expectedScale(truth);
  await upload(page, 'survey-photo.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  const got = await scaleValue(page);
  assert(near(got, pxPerMm, 0.005), `px/mm ${got}, truth ${pxPerMm.toFixed(4)} (${image})`);
  const source = await page.getByTestId('scale-source').textContent();
  assert(source.includes(`${marker.dictionary} #${marker.id}`), `scale-source "${source}"`);
  const canvas = page.getByTestId('photo-canvas');
  assert((await canvas.getAttribute('data-markers')) === '1', 'one marker outlined');
  assert((await canvas.getAttribute('data-photo-size')) === `${truth.width}x${truth.height}`, 'photo size');
  const ranIn = await page.getByTestId('analysis-info').getAttribute('data-ran-in');
  assert(ranIn === 'worker', `analysis ran in "${ranIn}", not the worker`);
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  report.small = { got, truth: pxPerMm, relErrPct: (100 * (got - pxPerMm)) / pxPerMm };
  await page.close();
});

test('a corrupt or non-image file gives a clear error and keeps the earlier photo and scale', async ({ context, url }) => {
  const { page, errors } = await openApp(context, url);
  const { bytes } = await fixture('marker');
  await upload(page, 'survey-photo.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  const before = await scaleValue(page);
  const bad = [
    ['notes.txt', 'text/plain', Buffer.from('this is not a photo\n')],
    ['damaged.jpg', 'image/jpeg', Buffer.concat([bytes.subarray(0, 4), Buffer.from(Array.from({ length: 5000 }, (_, i) => (i * 2654435761) >>> 24))])],
    ['empty.jpg', 'image/jpeg', Buffer.alloc(0)],
  ];
  for (const [name, type, buf] of bad) {
    await upload(page, name, type, buf);
    const err = page.getByTestId('error-message');
    await page.waitForFunction((n) => document.querySelector('[data-testid="error-message"]')?.textContent.includes(n), name, { timeout: 30_000 });
    const text = await err.textContent();
    assert(text.includes(name), `error names the file: "${text}"`);
    assert(text.length > name.length + 20, `error says why: "${text}"`);
    assert(Math.abs((await scaleValue(page)) - before) < 1e-9, 'earlier scale still shown');
    assert((await page.getByTestId('photo-canvas').count()) === 1, 'earlier photo still shown');
  }
  // The page keeps working: a good photo again clears the error.
  await upload(page, 'again.jpg', 'image/jpeg', bytes, 'file-input');
  await page.getByTestId('error-message').waitFor({ state: 'detached', timeout: 60_000 });
  assert(Math.abs((await scaleValue(page)) - before) < 1e-9, 'same scale again');
  const pageErrors = errors.filter((e) => !/lise: analysis/.test(e));
  assert(pageErrors.length === 0, `page errors: ${pageErrors.join(' | ')}`);
  await page.close();
});

test('the marker side in mm rescales the result and is remembered after a reload', async ({ context, url }) => {
  const { page } = await openApp(context, url);
  const input = page.getByLabel('Marker side (mm)');
  assert((await input.inputValue()) === '94', `default marker side ${await input.inputValue()}`);
  const { bytes } = await fixture('marker');
  await upload(page, 'survey-photo.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  const at94 = await scaleValue(page);
  await input.fill('47');
  await page.waitForFunction((v) => {
    const t = document.querySelector('[data-testid="scale-value"]').textContent;
    return Math.abs(parseFloat(t) - v) < 1e-3 * v;
  }, at94 * 2);
  const src = await page.locator('.readout .source').textContent();
  assert(src.includes('47 mm'), `source names the size: "${src}"`);
  await input.fill('0');
  assert((await page.getByText(/Enter a size from 1 to 2000 mm/).count()) === 1, 'invalid size explained');
  assert(near(await scaleValue(page), at94 * 2, 1e-3), 'invalid entry keeps the last valid size');
  await input.fill('47');
  await page.reload();
  await page.getByTestId('marker-mm-input').waitFor();
  assert((await page.getByTestId('marker-mm-input').inputValue()) === '47', 'remembered in localStorage');
  await page.evaluate(() => localStorage.clear());
  await page.close();
});

test('EXIF orientation is respected (a portrait photo stays portrait, the marker still found)', async ({ context, url }) => {
  const { page, errors } = await openApp(context, url);
  const { bytes, truth } = await fixture('marker');
  const { pxPerMm } = expectedScale(truth);
  await upload(page, 'rotated.jpg', 'image/jpeg', withExifOrientation6(bytes));
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  const canvas = page.getByTestId('photo-canvas');
  assert((await canvas.getAttribute('data-photo-size')) === `${truth.height}x${truth.width}`, 'decoded turned upright');
  const [w, h] = [Number(await canvas.getAttribute('width')), Number(await canvas.getAttribute('height'))];
  assert(h > w, `preview is portrait (${w}×${h})`);
  assert(near(await scaleValue(page), pxPerMm, 0.005), 'same scale after turning');
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('a photo without a marker says so', async ({ context, url }) => {
  const { page } = await openApp(context, url);
  const { bytes } = await fixture('blank');
  await upload(page, 'blank.jpg', 'image/jpeg', bytes);
  await page.getByTestId('no-marker').waitFor({ timeout: 60_000 });
  assert((await page.getByTestId('scale-value').count()) === 0, 'no scale shown');
  await page.close();
});

test('a 20 MP photo is measured while the page stays responsive (longest stall reported)', async ({ context, url }) => {
  const { page, errors } = await openApp(context, url);
  const { truth, bytes } = await fixture('big');
  const { pxPerMm } = expectedScale(truth);
  // Playwright's setInputFiles copies the file into the page on the page's own
  // thread (~0.6 s for 5 MB), which is no work of the app's: make the File in
  // the page first, then hand it to the input as a picker would.
  await page.evaluate((b64) => {
    const bin = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
    window.__bigFile = new File([bin], 'big.jpg', { type: 'image/jpeg' });
  }, bytes.toString('base64'));
  await page.waitForTimeout(500);
  await page.evaluate(() => window.__stalls.reset());
  const t0 = Date.now();
  await page.evaluate(() => {
    const input = document.querySelector('[data-testid="photo-input"]');
    const dt = new DataTransfer();
    dt.items.add(window.__bigFile);
    input.files = dt.files;
    input.dispatchEvent(new Event('change', { bubbles: true }));
  });
  // While it works, the page shows what it is doing.
  await page.getByTestId('status').filter({ hasText: /Decoding|Looking/ }).waitFor({ timeout: 30_000 });
  await page.getByTestId('scale-value').waitFor({ timeout: 300_000 });
  await settled(page);
  const wall = Date.now() - t0;
  await page.waitForTimeout(300);
  const stalls = await page.evaluate(() => ({ longTask: window.__stalls.longTask, frameGap: window.__stalls.frameGap }));
  const got = await scaleValue(page);
  const info = await page.getByTestId('analysis-info').textContent();
  report.big = {
    size: `${truth.width}x${truth.height}`, bytes: bytes.length, got, truth: pxPerMm, wallMs: wall,
    longestLongTaskMs: stalls.longTask, longestFrameGapMs: stalls.frameGap, info,
  };
  const longTask = stalls.longTask > 0 ? `${stalls.longTask.toFixed(0)} ms` : 'none (no task over 50 ms)';
  console.log(`   20 MP: ${info}; end to end ${(wall / 1000).toFixed(1)} s; longest main-thread task: ` +
    `${longTask}; longest gap between frames ${stalls.frameGap.toFixed(0)} ms`);
  assert(near(got, pxPerMm, 0.005), `px/mm ${got}, truth ${pxPerMm.toFixed(4)}`);
  assert((await page.getByTestId('photo-canvas').getAttribute('data-photo-size')) === `${truth.width}x${truth.height}`, 'size');
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

/** Starts the texture estimate and waits for its result; returns the shown figures. */
async function textureEstimate(page, timeout = 300_000) {
  const value = page.getByTestId('texture-value');
  const before = (await value.count()) ? await value.getAttribute('data-run') : null;
  await page.getByTestId('estimate-button').click();
  await page.waitForFunction((old) => {
    const v = document.querySelector('[data-testid="texture-value"]');
    return v && v.dataset.run !== old;
  }, before, { timeout });
  const shown = parseFloat(await value.textContent());
  const range = (await page.getByTestId('texture-range').textContent()).split(/[–-]/).map(parseFloat);
  const backend = await page.getByTestId('backend-name').textContent();
  const fallback = await page.getByTestId('backend-fallback').textContent({ timeout: 100 }).catch(() => null);
  return { value: shown, range, backend, fallback, timing: await page.locator('.timing').last().textContent() };
}

test('the texture estimate of a 20 MP photo runs on WebGPU in the worker: value, range and backend shown, page responsive', async ({ context, url }) => {
  const { page, errors } = await openApp(context, `${url}?backend=webgpu`);
  const { truth, bytes } = await fixture('big');
  await upload(page, 'big.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 300_000 });
  await settled(page);
  await page.waitForTimeout(300);
  await page.evaluate(() => window.__stalls.reset());
  const t0 = Date.now();
  const got = await textureEstimate(page);
  const wall = Date.now() - t0;
  const stalls = await page.evaluate(() => ({ longTask: window.__stalls.longTask, frameGap: window.__stalls.frameGap }));
  report.texture = { ...got, truth: truth.px_per_mm, wallMs: wall, longestLongTaskMs: stalls.longTask, longestFrameGapMs: stalls.frameGap };
  console.log(`   texture estimate: ${got.value} px/mm (${got.range.join('–')}), truth ${truth.px_per_mm.toFixed(3)}; ${got.timing}; ` +
    `end to end ${(wall / 1000).toFixed(1)} s; longest main-thread task ${stalls.longTask.toFixed(0)} ms, longest frame gap ${stalls.frameGap.toFixed(0)} ms`);
  assert(Number.isFinite(got.value) && got.value > 0, `texture value ${got.value}`);
  assert(got.range[0] <= got.value && got.value <= got.range[1], `range ${got.range} around ${got.value}`);
  assert(got.backend === 'WebGPU', `backend ${got.backend} (${got.fallback})`);
  // The demo model was trained on synthetic textures of this kind: it must land in the right region.
  assert(got.value / truth.px_per_mm > 0.5 && got.value / truth.px_per_mm < 2, `${got.value} against ${truth.px_per_mm}`);
  assert(await page.getByTestId('texture-vs-marker').isVisible(), 'the difference from the marker is shown');
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('a running texture estimate can be cancelled, and run again afterwards', async ({ context, url }) => {
  // WebGPU on SwiftShader is slow enough here to catch the estimate running.
  const { page, errors } = await openApp(context, `${url}?backend=webgpu`);
  const { bytes } = await fixture('marker');
  await upload(page, 'marker.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  await page.getByTestId('estimate-button').click();
  await page.getByTestId('estimate-progress').filter({ hasText: /of 50 patches/ }).waitFor({ timeout: 120_000 });
  await page.getByRole('button', { name: 'Cancel' }).click();
  const message = await page.getByTestId('estimate-error').textContent({ timeout: 120_000 });
  assert(/cancelled after \d+ of 50 patches/.test(message), `message: ${message}`);
  assert(await page.getByTestId('scale-value').isVisible(), 'the marker scale is still shown');
  const got = await textureEstimate(page);
  assert(Number.isFinite(got.value) && got.value > 0, `texture value ${got.value}`);
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('by default the estimate runs on the faster backend and says why it is not WebGPU', async ({ context, url }) => {
  const { page, errors } = await openApp(context, url);
  const { bytes } = await fixture('marker');
  await upload(page, 'marker.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  const got = await textureEstimate(page);
  console.log(`   texture estimate, backend chosen automatically: ${got.value} px/mm; ${got.timing}; ${got.fallback ?? ''}`);
  assert(got.backend === 'WebGPU' || /faster/.test(got.fallback ?? ''), `backend ${got.backend} (${got.fallback})`);
  // Again: the started model is kept, and gives the same answer.
  const again = await textureEstimate(page);
  assert(again.value === got.value && again.backend === got.backend, `${JSON.stringify(again)} after ${JSON.stringify(got)}`);
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('the model starts when a photo is shown, so the button does not wait for it; the next photo finds it started; the same answer cold or warm', async ({ context, url }) => {
  const { bytes } = await fixture('blank');
  // Cold: the button pressed the moment the photo shows, while its model starts.
  const cold = await openApp(context, url);
  await upload(cold.page, 'blank.jpg', 'image/jpeg', bytes);
  await cold.page.getByTestId('no-marker').waitFor({ timeout: 60_000 });
  let t0 = Date.now();
  const first = await textureEstimate(cold.page);
  const coldMs = Date.now() - t0;
  assert(cold.errors.length === 0, `page errors: ${cold.errors.join(' | ')}`);
  await cold.page.close();

  // Warm: the model started while the user looks at the photo.
  const { page, errors } = await openApp(context, url);
  await upload(page, 'blank.jpg', 'image/jpeg', bytes);
  const button = page.locator('[data-testid="estimate-button"][data-engine]');
  await button.waitFor({ timeout: 120_000 });
  const startedMs = parseFloat(await button.getAttribute('data-engine-ms'));
  assert(Number.isFinite(startedMs), `the start is timed: ${await button.getAttribute('data-engine-ms')}`);
  assert((await button.getAttribute('data-engine')) === (first.backend === 'WebGPU' ? 'webgpu' : 'cpu'), 'started on the backend the estimate runs on');
  t0 = Date.now();
  const warm = await textureEstimate(page);
  const warmMs = Date.now() - t0;
  t0 = Date.now();
  const again = await textureEstimate(page);
  const againMs = Date.now() - t0;
  assert(warm.backend === first.backend && Math.abs(warm.value / first.value - 1) < 1e-3, `warm ${warm.value} (${warm.backend}) against cold ${first.value} (${first.backend})`);
  assert(again.value === warm.value, `again ${again.value} against ${warm.value}`);

  // The next photo: the model is there already, not started a second time.
  const { bytes: other } = await fixture('marker');
  await upload(page, 'marker.jpg', 'image/jpeg', other);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  await page.waitForFunction(() => document.querySelector('[data-testid="estimate-button"]')?.dataset.engine, null, { timeout: 60_000 });
  assert((await page.getByTestId('estimate-button').getAttribute('data-engine-ms')) === null, 'the model kept from the photo before');
  t0 = Date.now();
  const next = await textureEstimate(page);
  const nextMs = Date.now() - t0;
  report.warmStart = { coldMs, startedMs, warmMs, againMs, nextMs, backend: warm.backend };
  console.log(`   from the button to the result (${warm.backend}): cold ${coldMs} ms; warm ${warmMs} ms (the model started in ${startedMs.toFixed(0)} ms when the photo was shown), again ${againMs} ms, next photo ${nextMs} ms (${next.timing})`);
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('an estimate reads its patches on every core: helper workers give the answer of one worker, timed against it, the longest main-thread task reported', async ({ context, url }) => {
  const { bytes } = await fixture('blank');
  const workersOf = async (page) => {
    const shown = page.getByTestId('estimate-workers');
    return (await shown.count()) ? parseInt(await shown.getAttribute('data-workers'), 10) : 1;
  };
  // Five estimates of one photo, once `wanted` workers read them (the
  // helpers start with the model, when the photo is shown, and may still be
  // starting at the first estimate).
  const timed = async (address, wanted) => {
    const { page, errors } = await openApp(context, address);
    const helpers = [];
    page.on('console', (m) => { if (/helper worker ready/.test(m.text())) helpers.push(m.text()); });
    await upload(page, 'blank.jpg', 'image/jpeg', bytes);
    await page.locator('[data-testid="estimate-button"][data-engine]').waitFor({ timeout: 120_000 });
    for (let k = 0; k < 20; k++) {
      await textureEstimate(page);
      if ((await workersOf(page)) === wanted) break;
      await page.waitForTimeout(500);
    }
    await page.evaluate(() => window.__stalls.reset());
    const runs = [];
    for (let k = 0; k < 5; k++) {
      const t0 = Date.now();
      const got = await textureEstimate(page);
      const wallMs = Date.now() - t0;
      const workerMs = parseFloat(await page.locator('.timing').last().getAttribute('data-ms'));
      const value = await page.getByTestId('texture-value').getAttribute('data-value');
      const workers = await workersOf(page);
      runs.push({ wallMs, workerMs, value, workers, backend: got.backend });
    }
    const stalls = await page.evaluate(() => ({ longTask: window.__stalls.longTask, frameGap: window.__stalls.frameGap }));
    assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
    await page.close();
    const median = (xs) => [...xs].sort((a, b) => a - b)[Math.floor(xs.length / 2)];
    return { runs, helpers, stalls, wallMs: median(runs.map((r) => r.wallMs)), workerMs: median(runs.map((r) => r.workerMs)) };
  };
  const device = await context.newPage().then(async (p) => {
    await p.goto(url);
    const d = await p.evaluate(() => ({ cores: navigator.hardwareConcurrency, memory: navigator.deviceMemory }));
    await p.close();
    return d;
  });
  const { cores, memory } = device;
  // As src/inference/spread.rs sizes the pool by default: one helper per core beyond the first two,
  // at most 3, at most one per GiB; at least two workers here, asked for where that gives fewer.
  const helpersByDefault = Math.min(Math.max(cores - 2, 0), 3, memory === undefined ? 3 : Math.floor(memory));
  const helpersWanted = Math.max(helpersByDefault, 1);
  const one = await timed(`${url}?backend=cpu&workers=1`, 1);
  const pool = await timed(helpersByDefault ? `${url}?backend=cpu` : `${url}?backend=cpu&workers=2`, 1 + helpersWanted);
  report.pool = { device, one, pool };
  console.log(`   50 patches on ${cores} cores (${memory ?? '?'} GiB): one worker ${one.workerMs} ms (click to result ${one.wallMs} ms), ` +
    `${pool.runs[0].workers} workers ${pool.workerMs} ms (${pool.wallMs} ms), ${(one.workerMs / pool.workerMs).toFixed(2)}× faster; ` +
    `longest main-thread task ${pool.stalls.longTask.toFixed(0)} ms; ${pool.helpers.join('; ')}`);
  for (const r of one.runs) assert(r.workers === 1 && r.backend === 'the CPU', `workers=1 gave ${JSON.stringify(r)}`);
  for (const r of pool.runs) assert(r.workers === 1 + helpersWanted, `${r.workers} workers read the patches, wanted ${1 + helpersWanted} (${JSON.stringify(device)})`);
  // The same patches through the same network: the very same median, to the last bit.
  const values = new Set([...one.runs, ...pool.runs].map((r) => r.value));
  assert(values.size === 1, `estimates differ: ${[...values].join(', ')}`);
});

test('without a WebGPU adapter the texture estimate runs on the CPU and says so', async ({ url }) => {
  // Chromium without --enable-unsafe-webgpu has navigator.gpu but finds no adapter here.
  const plain = await chromium.launch({
    executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
    headless: true,
    args: CHROMIUM_ARGS.filter((a) => a !== '--enable-unsafe-webgpu'),
  });
  try {
    const context = await plain.newContext({ viewport: { width: 1280, height: 800 } });
    const { page, errors } = await openApp(context, url);
    const { bytes } = await fixture('marker');
    await upload(page, 'marker.jpg', 'image/jpeg', bytes);
    await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
    await settled(page);
    await page.waitForTimeout(300);
    await page.evaluate(() => window.__stalls.reset());
    const got = await textureEstimate(page);
    const stalls = await page.evaluate(() => ({ longTask: window.__stalls.longTask, frameGap: window.__stalls.frameGap }));
    report.textureCpu = { ...got, longestLongTaskMs: stalls.longTask, longestFrameGapMs: stalls.frameGap };
    console.log(`   texture estimate without a WebGPU adapter: ${got.value} px/mm; ${got.timing}; ${got.fallback}; ` +
      `longest main-thread task ${stalls.longTask.toFixed(0)} ms, longest frame gap ${stalls.frameGap.toFixed(0)} ms`);
    assert(got.backend === 'the CPU', `backend ${got.backend}`);
    assert(/WebGPU/.test(got.fallback ?? ''), `fallback reason: ${got.fallback}`);
    assert(Number.isFinite(got.value) && got.value > 0, `texture value ${got.value}`);
    assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  } finally {
    await plain.close();
  }
});

test('a new photo chosen while one is being analysed replaces it', async ({ context, url }) => {
  const { page, errors } = await openApp(context, url);
  const big = await fixture('big');
  const small = await fixture('marker');
  await upload(page, 'big.jpg', 'image/jpeg', big.bytes);
  await page.getByTestId('status').filter({ hasText: 'big.jpg' }).waitFor({ timeout: 30_000 });
  await upload(page, 'small.jpg', 'image/jpeg', small.bytes, 'file-input');
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  await settled(page);
  await page.waitForTimeout(1500); // a late answer about big.jpg would land by now
  const size = await page.getByTestId('photo-canvas').getAttribute('data-photo-size');
  assert(size === `${small.truth.width}x${small.truth.height}`, `shows the second photo (${size})`);
  assert(near(await scaleValue(page), expectedScale(small.truth).pxPerMm, 0.005), 'scale of the second photo');
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('without a worker the page says why, and keeps what it has', async ({ context, url }) => {
  await context.route('**/worker.js*', (route) => route.abort());
  const { page } = await openApp(context, url);
  const { bytes } = await fixture('marker');
  await upload(page, 'survey-photo.jpg', 'image/jpeg', bytes);
  const banner = page.getByTestId('error-message');
  await banner.waitFor({ timeout: 60_000 });
  const text = await banner.textContent();
  assert(/analysis worker could not (start|be started)/.test(text), `says the worker did not start: "${text}"`);
  // The page itself still works: its controls answer.
  await page.getByTestId('marker-mm-input').fill('75');
  assert((await page.getByTestId('marker-mm-input').inputValue()) === '75', 'marker field still usable');
  await page.close();
});

test('first view: the page shows before its module arrives, and the app takes its place without a shift', async ({ browser, url }) => {
  // Where the first view's parts sit, by their text, at a phone's width.
  const boxes = (page) => page.evaluate(() => {
    const app = document.getElementById('app');
    const out = {};
    for (const el of app.querySelectorAll('h1, h2, p, label.button')) {
      const key = `${el.tagName}:${el.textContent.trim().slice(0, 40)}`;
      if (key in out) continue;
      const r = el.getBoundingClientRect();
      out[key] = [r.x, r.y, r.width, r.height].map(Math.round);
    }
    return out;
  });
  const viewport = { width: 412, height: 823 };
  const still = await browser.newContext({ javaScriptEnabled: false, viewport });
  const first = await still.newPage();
  await first.goto(url);
  const before = await boxes(first);
  await still.close();
  const live = await browser.newContext({ viewport });
  const page = await live.newPage();
  await page.addInitScript(() => {
    window.__shift = 0;
    new PerformanceObserver((l) => { for (const e of l.getEntries()) if (!e.hadRecentInput) window.__shift += e.value; })
      .observe({ type: 'layout-shift', buffered: true });
  });
  await page.goto(url);
  await page.getByTestId('photo-input').waitFor({ state: 'attached' });
  // At a phone's width the model card is folded: its description arrives unseen.
  await page.locator('[data-testid=model-meta][data-loaded=true]').waitFor({ state: 'attached', timeout: 60_000 });
  const after = await boxes(page);
  const shift = await page.evaluate(() => window.__shift);
  await live.close();
  const keys = Object.keys(before);
  assert(keys.length >= 8, `the static first view has its parts (${keys.join(', ')})`);
  for (const key of keys) {
    if (/^P:(Loading the bundled model|Its accuracy)/.test(key)) continue; // replaced by the model's description
    assert(after[key], `"${key}" of the first view is not in the app`);
    assert(before[key].every((v, i) => Math.abs(v - after[key][i]) <= 1), `"${key}" moved: ${before[key]} → ${after[key]}`);
  }
  report.firstView = { layoutShift: shift };
  console.log(`   first view → app: cumulative layout shift ${shift.toFixed(4)}`);
  assert(shift < 0.02, `the page shifted by ${shift.toFixed(4)} while starting`);
});

test('a browser without WebAssembly SIMD is told so, and the app does not start', async ({ browser, url }) => {
  const context = await browser.newContext();
  await context.addInitScript(() => { WebAssembly.validate = () => false; });
  const page = await context.newPage();
  await page.goto(url);
  const note = page.getByTestId('unsupported');
  await note.waitFor({ timeout: 10_000 });
  const text = await note.textContent();
  assert(/needs WebAssembly with SIMD/.test(text), `message: ${text}`);
  assert((await note.getAttribute('role')) === 'alert', 'announced');
  await page.waitForTimeout(1_000);
  assert((await page.getByTestId('photo-input').count()) === 0, 'the app did not start');
  await context.close();
});

test('controls are labelled and reachable with the keyboard', async ({ context, url }) => {
  const { page } = await openApp(context, url);
  for (const label of ['Take photo', 'Choose file', 'Marker side (mm)']) {
    assert((await page.getByLabel(label).count()) === 1, `control labelled "${label}"`);
  }
  const seen = [];
  for (let i = 0; i < 6; i++) {
    await page.keyboard.press('Tab');
    seen.push(await page.evaluate(() => document.activeElement?.getAttribute('data-testid') ?? document.activeElement?.tagName));
  }
  for (const id of ['photo-input', 'file-input', 'marker-mm-input']) {
    assert(seen.includes(id), `Tab reaches ${id} (saw ${seen.join(', ')})`);
  }
  // On a wide screen the cards are open and have no toggle to tab through.
  await page.getByTestId('model-meta').waitFor({ state: 'visible', timeout: 60_000 });
  assert(!(await page.locator('.fold-toggle').first().isVisible()), 'a fold toggle shows on a wide screen');
  await page.close();
});

/** Where the photo, the toolbar and the scale lie in the first screen, and whether the page scrolls sideways. */
async function firstScreen(page, deviceWidth) {
  return page.evaluate((deviceWidth) => {
    const box = (id) => document.querySelector(`[data-testid="${id}"]`)?.getBoundingClientRect();
    const photo = box('photo-canvas');
    const bar = document.querySelector('.toolbar').getBoundingClientRect();
    const scale = box('scale-value');
    const h = window.innerHeight;
    // The photo's height that shows: inside the window and not under the bar.
    const visible = Math.max(0, Math.min(photo.bottom, h, bar.top > photo.top ? bar.top : h) - Math.max(photo.top, 0));
    return {
      // The device's width, not innerWidth: a phone widens its layout viewport to what overflows.
      h, w: deviceWidth, innerWidth: window.innerWidth, visible, photoTop: photo.top, photoBottom: photo.bottom,
      barTop: bar.top, barBottom: bar.bottom, scaleTop: scale?.top, scrollWidth: document.documentElement.scrollWidth,
    };
  }, deviceWidth);
}

test('on a phone (390×844, portrait and landscape) the photo takes most of the first screen, the tools one bar at the foot, nothing scrolls sideways', async ({ browser, url }) => {
  const context = await browser.newContext({ viewport: { width: 390, height: 844 }, deviceScaleFactor: 2, isMobile: true, hasTouch: true });
  try {
    const { page, errors } = await openApp(context, url);
    const { bytes } = await fixture('marker');
    // As a phone held upright takes it: a portrait photo.
    await upload(page, 'pier-3.jpg', 'image/jpeg', withExifOrientation6(bytes));
    await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
    await settled(page);
    let s = await firstScreen(page, 390);
    assert(s.visible >= 0.55 * s.h, `the photo shows ${s.visible.toFixed(0)} px of ${s.h} (${(100 * s.visible / s.h).toFixed(0)} %)`);
    assert(s.barTop >= 0.7 * s.h && s.barBottom <= s.h + 0.5, `the toolbar at ${s.barTop.toFixed(0)}–${s.barBottom.toFixed(0)} of ${s.h}`);
    assert(s.scrollWidth <= s.w && s.innerWidth === s.w, `sideways scroll: ${s.scrollWidth} px wide in ${s.w} (layout viewport ${s.innerWidth})`);
    assert(s.photoTop < 0.2 * s.h, `the photo starts at ${s.photoTop.toFixed(0)} px`);
    const portrait = s;
    // Every tool stays reachable in the bar, by its name.
    for (const id of ['tool-select', 'tool-line', 'tool-polyline', 'tool-width', 'undo', 'redo', 'zoom-in']) {
      const b = page.getByTestId(id);
      await b.scrollIntoViewIfNeeded();
      assert(await b.isVisible(), `${id} reachable`);
    }
    // The bar shows icons, each button still named by its tool.
    const line = page.getByTestId('tool-line');
    const label = await line.locator('.label').boundingBox();
    const glyph = await line.locator('svg').boundingBox();
    assert(label === null || label.width <= 1, `the line tool's name shows (${JSON.stringify(label)})`);
    assert(glyph && glyph.width >= 16, `the line tool's icon is ${JSON.stringify(glyph)}`);
    assert((await page.getByRole('button', { name: /^Line\b/ }).count()) === 1, 'the line tool is named "Line"');
    // The panels below the photo are their titles until tapped.
    for (const heading of ['model-heading', 'details-heading', 'inspections-heading']) {
      const card = page.locator(`section[aria-labelledby="${heading}"]`);
      const toggle = card.locator('.fold-toggle');
      assert(!(await card.locator('.fold-body').isVisible()), `${heading}: folded at first`);
      assert((await toggle.getAttribute('aria-expanded')) === 'false', `${heading}: says it is folded`);
    }
    const model = page.locator('section[aria-labelledby="model-heading"]');
    await model.locator('.fold-toggle').tap();
    await model.getByTestId('model-meta').waitFor({ state: 'visible', timeout: 5_000 });
    assert((await model.locator('.fold-toggle').getAttribute('aria-expanded')) === 'true', 'the model card says it is open');
    await model.locator('.fold-toggle').tap();
    await model.getByTestId('model-meta').waitFor({ state: 'hidden', timeout: 5_000 });
    await page.getByTestId('photo-canvas').scrollIntoViewIfNeeded();
    // A shape drawn: its size shows right under the photo once the page is scrolled to it.
    await page.getByTestId('tool-line').click();
    const box = await page.getByTestId('photo-canvas').boundingBox();
    await page.touchscreen.tap(box.x + 0.3 * box.width, box.y + 0.3 * box.height);
    await page.touchscreen.tap(box.x + 0.7 * box.width, box.y + 0.6 * box.height);
    await page.getByTestId('roi-row').first().waitFor({ timeout: 5_000 });
    await page.getByTestId('roi-row').first().click();
    await page.getByTestId('defect-editor').waitFor({ timeout: 5_000 });
    s = await firstScreen(page, 390);
    assert(s.scaleTop > s.photoBottom && s.scaleTop < s.photoBottom + 200, `the scale ${s.scaleTop?.toFixed(0)} px, under the photo at ${s.photoBottom.toFixed(0)}`);
    assert(s.scrollWidth <= s.w && s.innerWidth === s.w, `sideways scroll with a table: ${s.scrollWidth} px in ${s.w} (layout viewport ${s.innerWidth})`);
    // On its side.
    await page.setViewportSize({ width: 844, height: 390 });
    await page.waitForTimeout(300);
    await page.getByTestId('photo-canvas').scrollIntoViewIfNeeded();
    s = await firstScreen(page, 844);
    assert(s.scrollWidth <= s.w && s.innerWidth === s.w, `landscape sideways scroll: ${s.scrollWidth} in ${s.w}`);
    assert(s.barBottom <= s.h + 0.5 && s.barTop >= 0.7 * s.h, `landscape toolbar ${s.barTop.toFixed(0)}–${s.barBottom.toFixed(0)} of ${s.h}`);
    assert(s.visible >= 0.55 * s.h, `landscape: the photo shows ${s.visible.toFixed(0)} of ${s.h}`);
    console.log(`   portrait: photo ${(100 * portrait.visible / portrait.h).toFixed(0)} % of the height, bar ${portrait.barTop.toFixed(0)}–${portrait.barBottom.toFixed(0)} px; landscape: photo ${(100 * s.visible / s.h).toFixed(0)} %`);
    report.phoneLayout = { portraitPhotoShare: portrait.visible / portrait.h, landscapePhotoShare: s.visible / s.h };
    assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  } finally {
    await context.close();
  }
});

if (shots) test('screenshots with a detected marker (phone 390×844, desktop 1280×800)', async ({ browser, url }) => {
  await mkdir(shots, { recursive: true });
  const { bytes } = await fixture('marker');
  for (const [name, viewport, scale] of [['app-phone.png', { width: 390, height: 844 }, 2], ['app-desktop.png', { width: 1280, height: 800 }, 1]]) {
    const context = await browser.newContext({ viewport, deviceScaleFactor: scale, isMobile: scale > 1, hasTouch: scale > 1 });
    const { page } = await openApp(context, `${url}?backend=cpu`);
    // On the phone, as a phone held upright takes it: portrait.
    await upload(page, 'survey-photo.jpg', 'image/jpeg', scale > 1 ? withExifOrientation6(bytes) : bytes);
    await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
    // A crack length and a width drawn, and the texture estimate beside the marker's.
    const box = await page.getByTestId('photo-canvas').boundingBox();
    await page.getByTestId('tool-polyline').click();
    for (const [fx, fy] of [[0.12, 0.85], [0.3, 0.7], [0.45, 0.72], [0.62, 0.6]]) {
      await page.mouse.click(box.x + fx * box.width, box.y + fy * box.height);
    }
    await page.getByTestId('finish-shape').click();
    await page.getByTestId('tool-width').click();
    await page.mouse.click(box.x + 0.3 * box.width, box.y + 0.69 * box.height);
    await page.mouse.click(box.x + 0.302 * box.width, box.y + 0.71 * box.height);
    await page.getByTestId('tool-width').click();
    await textureEstimate(page);
    await page.waitForTimeout(200);
    // The phone's first screen, as the inspector sees it: the photo and the tool bar at its foot.
    await page.evaluate(() => window.scrollTo(0, 0));
    await page.screenshot({ path: join(shots, name) });
    await context.close();
  }
});

test('a polyline drawn along a crack on a tilted photo measures its true length on the surface (within 1 %), undo and redo', async ({ context, url }) => {
  const { page, errors } = await openApp(context, url);
  const { truth, bytes } = await fixture('marker');
  await upload(page, 'marker.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  const scale = await scaleValue(page);
  await page.getByTestId('tool-polyline').click();
  const canvas = page.getByTestId('photo-canvas');
  const box = await canvas.boundingBox();
  // Three points, in fractions of the shown photo.
  const at = [[0.1, 0.8], [0.35, 0.55], [0.7, 0.65]];
  for (const [fx, fy] of at) await page.mouse.click(box.x + fx * box.width, box.y + fy * box.height);
  await page.keyboard.press('Enter');
  await page.getByTestId('roi-row').first().waitFor({ timeout: 5_000 });
  let px = 0;
  for (let i = 1; i < at.length; i++) {
    px += Math.hypot((at[i][0] - at[i - 1][0]) * truth.width, (at[i][1] - at[i - 1][1]) * truth.height);
  }
  const cell = page.getByTestId('roi-size').first();
  const mm = parseFloat(await cell.getAttribute('data-value'));
  const shown = await cell.textContent();
  // The photo is tilted: the polyline is carried onto the plane the marker fixes.
  let trueMm = 0;
  for (let i = 1; i < at.length; i++) {
    const [x0, y0] = onSurface(truth, at[i - 1][0] * truth.width, at[i - 1][1] * truth.height);
    const [x1, y1] = onSurface(truth, at[i][0] * truth.width, at[i][1] * truth.height);
    trueMm += Math.hypot(x1 - x0, y1 - y0);
  }
  const along = parseFloat(await page.getByTestId('roi-scale').first().getAttribute('data-value'));
  console.log(`   polyline of ${px.toFixed(1)} px: ${shown} (${mm.toFixed(2)} mm at ${along.toFixed(4)} px/mm along it; true length ` +
    `${trueMm.toFixed(2)} mm; through the marker's one figure, ${scale} px/mm, ${(px / scale).toFixed(2)} mm)`);
  assert(near(mm, trueMm, 0.01), `${mm} mm, true length ${trueMm} mm`);
  assert(near(along * mm, px, 0.005), `measured over ${along * mm} px, the polyline is ${px} px`);
  assert(/\d (mm|cm|m)\b/.test(shown), `shown: ${shown}`);
  assert(/marker/.test(await page.getByTestId('measure-scale-source').textContent()), 'the scale is named');
  // A width gauge with the keyboard shortcut, then undo and redo.
  await page.keyboard.press('w');
  await page.mouse.click(box.x + 0.5 * box.width, box.y + 0.2 * box.height);
  await page.mouse.click(box.x + 0.505 * box.width, box.y + 0.2 * box.height);
  await page.getByTestId('roi-row').nth(1).waitFor({ timeout: 5_000 });
  assert(/grade/.test(await page.getByTestId('roi-row').nth(1).textContent()), 'a width is graded');
  await page.keyboard.press('Control+z');
  await page.waitForFunction(() => document.querySelectorAll('[data-testid="roi-row"]').length === 1);
  await page.keyboard.press('Control+Shift+z');
  await page.waitForFunction(() => document.querySelectorAll('[data-testid="roi-row"]').length === 2);
  const csv = page.waitForEvent('download');
  await page.getByTestId('export-csv').click();
  const text = await (await (await csv).createReadStream()).toArray().then((c) => Buffer.concat(c).toString());
  assert(text.startsWith('index,name,defect,kind,value') && text.split('\r\n').length >= 4, `csv: ${text.slice(0, 200)}`);
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

/** The length in photo px of a drag from `a` to `b` (CSS px on the canvas) at zoom `z`. */
function photoLength(a, b, box, truth, z) {
  return Math.hypot(((b[0] - a[0]) * truth.width) / (box.width * z), ((b[1] - a[1]) * truth.height) / (box.height * z));
}

async function roiMm(page, i = 0) {
  return parseFloat(await page.getByTestId('roi-size').nth(i).getAttribute('data-value'));
}

/** The photo px the app measured ROI `i` over: its mm times the px/mm it was measured at (its own on a tilted photo). */
async function roiPx(page, i = 0) {
  return (await roiMm(page, i)) * parseFloat(await page.getByTestId('roi-scale').nth(i).getAttribute('data-value'));
}

/** The app in `context` with the marker photo measured: its page, truth, scale and canvas. */
async function openMarkerPhoto(context, url) {
  const { page, errors } = await openApp(context, url);
  const { truth, bytes } = await fixture('marker');
  await upload(page, 'marker.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  return { page, errors, truth, scale: await scaleValue(page), canvas: page.getByTestId('photo-canvas') };
}

test('touch: a pinch zooms about the fingers, two fingers pan, and taps draw a line that is measured over its pixel length (within 0.5 %)', async ({ browser, url }) => {
  const context = await browser.newContext({ viewport: { width: 412, height: 823 }, deviceScaleFactor: 2, isMobile: true, hasTouch: true });
  const { page, errors, truth, scale, canvas } = await openMarkerPhoto(context, url);
  await canvas.scrollIntoViewIfNeeded();
  const box = await canvas.boundingBox();
  // Real touch input (CDP), so the browser makes the pointer events itself.
  const cdp = await context.newCDPSession(page);
  const touch = (type, points) => cdp.send('Input.dispatchTouchEvent', { type, touchPoints: points.map(([x, y], id) => ({ x, y, id })) });
  const [cx, cy] = [box.x + 0.5 * box.width, box.y + 0.5 * box.height];
  const fingers = (half, dx = 0, dy = 0) => [[cx - half + dx, cy + dy], [cx + half + dx, cy + dy]];
  const origin = async () => (await canvas.getAttribute('data-origin')).split(',').map(Number);
  // Photo px under a screen point, at zoom z from origin o.
  const toPhoto = ([x, y], z, o) => [o[0] + ((x - box.x) * truth.width) / (box.width * z), o[1] + ((y - box.y) * truth.height) / (box.height * z)];
  // A pinch from 40 to 80 px apart doubles the zoom, about the fingers' midpoint.
  const under = toPhoto([cx, cy], 1, await origin());
  await touch('touchStart', fingers(20));
  for (let half = 22; half <= 40; half += 2) await touch('touchMove', fingers(half));
  await touch('touchEnd', []);
  const z = Number(await canvas.getAttribute('data-zoom'));
  assert(Math.abs(z - 2) < 0.02, `a pinch from 40 to 80 px apart zooms to ${z}, expected 2`);
  const still = toPhoto([cx, cy], z, await origin());
  assert(Math.hypot(still[0] - under[0], still[1] - under[1]) < 2, `the photo point under the fingers moved: ${under} → ${still}`);
  // Two fingers moved together 60 px left and 30 px up pan the photo with them.
  const before = await origin();
  await touch('touchStart', fingers(30));
  for (let s = 1; s <= 10; s++) await touch('touchMove', fingers(30, -6 * s, -3 * s));
  await touch('touchEnd', []);
  const after = await origin();
  const want = [(60 * truth.width) / (box.width * z), (30 * truth.height) / (box.height * z)];
  const got = [after[0] - before[0], after[1] - before[1]];
  console.log(`   touch: pinch to ${z.toFixed(3)}×; a 60 × 30 px two-finger pan moved the view ${got.map((v) => v.toFixed(1)).join(' × ')} photo px, expected ${want.map((v) => v.toFixed(1)).join(' × ')}`);
  assert(got.every((v, i) => Math.abs(v - want[i]) < 0.02 * want[i] + 0.5), `pan moved ${got}, expected ${want}`);
  // The line tool, then two taps: a line whose size is its photo length over the scale.
  // Later than a double tap after the pan's fingers lift, or the browser may
  // take the tool's tap for the second half of one and make no click.
  await page.waitForTimeout(400);
  await page.getByTestId('tool-line').tap();
  await page.waitForFunction(() => document.querySelector('[data-testid="tool-line"]').getAttribute('aria-pressed') === 'true', null, { timeout: 5_000 })
    .catch(() => { throw new Error('a tap on the line tool did not choose it'); });
  // Where the canvas is now: tapping the tool may have scrolled the page.
  await canvas.scrollIntoViewIfNeeded();
  const now = await canvas.boundingBox();
  const a = [now.x + 0.3 * now.width, now.y + 0.4 * now.height];
  const b = [now.x + 0.7 * now.width, now.y + 0.65 * now.height];
  for (const p of [a, b]) {
    // A finger's tap: down a moment, then up; the next one later than a double tap.
    await touch('touchStart', [p]);
    await page.waitForTimeout(60);
    await touch('touchEnd', []);
    await page.waitForTimeout(400);
  }
  await page.getByTestId('roi-row').first().waitFor({ timeout: 5_000 });
  const o = await origin();
  const shift = [now.x - box.x, now.y - box.y];
  const [pa, pb] = [a, b].map(([x, y]) => toPhoto([x - shift[0], y - shift[1]], z, o));
  const px = Math.hypot(pb[0] - pa[0], pb[1] - pa[1]);
  const [mm, measuredPx] = [await roiMm(page), await roiPx(page)];
  console.log(`   touch: a tapped line of ${px.toFixed(2)} px measures ${mm.toFixed(3)} mm over ${measuredPx.toFixed(2)} px (marker ${scale} px/mm)`);
  assert(near(measuredPx, px, 0.005), `measured over ${measuredPx} px, expected ${px}`);
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await context.close();
});

test('zoomed in with the wheel, a line is still measured over its pixel length (within 0.5 %); a dragged vertex, undo, delete', async ({ context, url }) => {
  const { page, errors, truth, scale, canvas } = await openMarkerPhoto(context, url);
  // Once the model has started for the photo (with its helper workers, which
  // load while the photo is shown): in one full run on two cores the wheel
  // notches below, sent while they loaded, did not zoom within 30 s (not
  // seen when the test runs alone).
  await page.locator('[data-testid="estimate-button"][data-engine]').waitFor({ timeout: 60_000 });
  const box = await canvas.boundingBox();
  assert((await page.getByTestId('zoom-level').textContent()).trim() === '100 %', 'starts fitted');
  // Zoom in about a point left of the middle, a few wheel notches.
  const anchor = [box.x + 0.4 * box.width, box.y + 0.45 * box.height];
  await page.mouse.move(...anchor);
  for (let i = 0; i < 4; i++) await page.mouse.wheel(0, -300);
  await page.waitForFunction(() => Number(document.querySelector('[data-testid="photo-canvas"]').dataset.zoom) > 4);
  const z = Number(await canvas.getAttribute('data-zoom'));
  const level = (await page.getByTestId('zoom-level').textContent()).trim();
  assert(level === `${Math.round(z * 100)} %`, `zoom level shown: ${level} at ${z}`);
  // A line from the anchor, 180 × 110 CSS px on screen.
  const a = anchor;
  const b = [anchor[0] + 180, anchor[1] + 110];
  await page.getByTestId('tool-line').click();
  await page.mouse.click(...a);
  await page.mouse.click(...b);
  await page.getByTestId('roi-row').first().waitFor({ timeout: 5_000 });
  const px = photoLength(a, b, box, truth, z);
  const [mm, measuredPx] = [await roiMm(page), await roiPx(page)];
  console.log(`   at zoom ${level}: a line of ${px.toFixed(2)} px measures ${mm.toFixed(3)} mm over ${measuredPx.toFixed(2)} px (marker ${scale} px/mm)`);
  assert(near(measuredPx, px, 0.005), `measured over ${measuredPx} px, expected ${px}`);
  // Select mode: click the line to select it, drag its far end 90 px right.
  await page.keyboard.press('v');
  await page.mouse.click((a[0] + b[0]) / 2, (a[1] + b[1]) / 2);
  await page.waitForFunction(() => document.querySelector('[data-testid="photo-canvas"]').dataset.selected === 'roi-0');
  assert((await page.getByTestId('roi-row').first().getAttribute('data-selected')) === 'true', 'its row is highlighted');
  const c = [b[0] + 90, b[1]];
  await page.mouse.move(...b);
  await page.mouse.down();
  await page.mouse.move(b[0] + 30, b[1], { steps: 3 });
  await page.mouse.move(...c, { steps: 5 });
  await page.mouse.up();
  const moved = photoLength(a, c, box, truth, z);
  await page.waitForFunction((want) => {
    const v = parseFloat(document.querySelector('[data-testid="roi-size"]').dataset.value);
    const at = parseFloat(document.querySelector('[data-testid="roi-scale"]').dataset.value);
    return Math.abs(v * at - want) <= 0.005 * want;
  }, moved, { timeout: 5_000 }).catch(async () => {
    throw new Error(`after the drag measured over ${await roiPx(page)} px, expected ${moved}`);
  });
  // The whole drag is one undo step.
  await page.keyboard.press('Control+z');
  assert(near(await roiMm(page), mm, 1e-9), `undo: ${await roiMm(page)} mm, before the drag ${mm}`);
  await page.keyboard.press('Control+Shift+z');
  assert(near(await roiPx(page), moved, 0.005), 'redo');
  // Delete with the key; undo; then select its row and delete with the button.
  await page.keyboard.press('Delete');
  await page.waitForFunction(() => document.querySelectorAll('[data-testid="roi-row"]').length === 0);
  await page.keyboard.press('Control+z');
  // A row is reached by keyboard too: focused, Enter selects its ROI.
  await page.keyboard.press('Escape');
  await page.waitForFunction(() => !document.querySelector('[data-testid="photo-canvas"]').dataset.selected);
  await page.getByTestId('roi-row').first().focus();
  await page.keyboard.press('Enter');
  await page.waitForFunction(() => document.querySelector('[data-testid="photo-canvas"]').dataset.selected === 'roi-0', null, { timeout: 5_000 })
    .catch(() => { throw new Error('Enter on a focused row did not select its ROI'); });
  await page.keyboard.press('Escape');
  await page.getByTestId('roi-row').first().click();
  assert((await canvas.getAttribute('data-selected')) === 'roi-0', 'a row click selects its ROI');
  await page.getByTestId('delete-roi').click();
  await page.waitForFunction(() => document.querySelectorAll('[data-testid="roi-row"]').length === 0);
  // The zoom buttons and keys; Fit shows the whole photo again.
  await page.getByTestId('zoom-fit').click();
  assert((await page.getByTestId('zoom-level').textContent()).trim() === '100 %', 'fit');
  await page.getByTestId('zoom-in').click();
  assert((await page.getByTestId('zoom-level').textContent()).trim() === '150 %', 'zoom in');
  await page.keyboard.press('-');
  assert((await page.getByTestId('zoom-level').textContent()).trim() === '100 %', 'zoom out with the key');
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('zoomed far into a 20 MP photo, the view is redrawn from the full-resolution photo and a short line still measures right', async ({ context, url }) => {
  const { page, errors } = await openApp(context, url);
  const { truth, bytes } = await fixture('big');
  await upload(page, 'big.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 300_000 });
  await settled(page);
  const scale = await scaleValue(page);
  const canvas = page.getByTestId('photo-canvas');
  const box = await canvas.boundingBox();
  assert((await canvas.getAttribute('data-detail')) === 'preview', 'fitted: the preview');
  const anchor = [box.x + 0.6 * box.width, box.y + 0.3 * box.height];
  await page.mouse.move(...anchor);
  for (let i = 0; i < 6; i++) await page.mouse.wheel(0, -300);
  await page.waitForFunction(() => document.querySelector('[data-testid="photo-canvas"]').dataset.detail === 'full', null, { timeout: 30_000 });
  const z = Number(await canvas.getAttribute('data-zoom'));
  const photoPxPerCss = truth.width / (box.width * z);
  await page.getByTestId('tool-line').click();
  const b = [anchor[0] + 150, anchor[1] - 40];
  await page.mouse.click(...anchor);
  await page.mouse.click(...b);
  await page.getByTestId('roi-row').first().waitFor({ timeout: 5_000 });
  const px = photoLength(anchor, b, box, truth, z);
  const [mm, measuredPx] = [await roiMm(page), await roiPx(page)];
  console.log(`   20 MP at ${(await page.getByTestId('zoom-level').textContent()).trim()}: ${photoPxPerCss.toFixed(3)} photo px per CSS px, full-resolution part shown; ` +
    `a line of ${px.toFixed(2)} px = ${mm.toFixed(3)} mm, measured over ${measuredPx.toFixed(2)} px (marker ${scale} px/mm)`);
  assert(photoPxPerCss < 1, `a photo pixel is larger than a CSS pixel (${photoPxPerCss})`);
  assert(near(measuredPx, px, 0.005), `measured over ${measuredPx} px, expected ${px}`);
  await page.getByTestId('zoom-fit').click();
  await page.waitForFunction(() => document.querySelector('[data-testid="photo-canvas"]').dataset.detail === 'preview');
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('the patch estimates are shown as a histogram whose counts add up to the patches', async ({ context, url }) => {
  const { page, errors } = await openApp(context, `${url}?backend=cpu`);
  const { bytes } = await fixture('marker');
  await upload(page, 'marker.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  assert((await page.getByTestId('patch-histogram').count()) === 0, 'no histogram before an estimate');
  const got = await textureEstimate(page);
  const chart = page.getByTestId('patch-histogram');
  const counts = (await chart.getAttribute('data-counts')).split(',').map(Number);
  const patches = Number(/(\d+) patches/.exec(got.timing)[1]);
  const label = await chart.getAttribute('aria-label');
  console.log(`   histogram of ${patches} patches: [${counts.join(', ')}]; "${label}"`);
  assert(counts.length >= 4 && counts.every(Number.isInteger), `counts ${counts}`);
  assert(counts.reduce((x, y) => x + y, 0) === patches, `counts ${counts} add up to ${patches}`);
  assert(label.includes(`${patches} patch estimates`) && /median/.test(label) && /middle half/.test(label), label);
  assert((await chart.locator('rect.bar').count()) === counts.filter((n) => n > 0).length, 'one bar per non-empty bin');
  assert((await chart.locator('line.median').count()) === 1 && (await chart.locator('rect.middle-half').count()) === 1, 'median and middle half marked');
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('a reference line over a known length gives the scale, named as such', async ({ context, url }) => {
  const { page, errors } = await openApp(context, url);
  const { truth, bytes } = await fixture('blank');
  await upload(page, 'blank.jpg', 'image/jpeg', bytes);
  await page.getByTestId('no-marker').waitFor({ timeout: 60_000 });
  const box = await page.getByTestId('photo-canvas').boundingBox();
  await page.getByTestId('tool-reference').click();
  await page.mouse.click(box.x + 0.2 * box.width, box.y + 0.5 * box.height);
  await page.mouse.click(box.x + 0.6 * box.width, box.y + 0.5 * box.height);
  await page.getByTestId('reference-mm-input').fill('100');
  const px = 0.4 * truth.width;
  await page.getByTestId('tool-line').click();
  // Typing the length may have scrolled the page: the photo is found again.
  await page.getByTestId('photo-canvas').scrollIntoViewIfNeeded();
  const again = await page.getByTestId('photo-canvas').boundingBox();
  await page.mouse.click(again.x + 0.2 * again.width, again.y + 0.7 * again.height);
  await page.mouse.click(again.x + 0.4 * again.width, again.y + 0.7 * again.height);
  await page.getByTestId('roi-row').first().waitFor({ timeout: 5_000 });
  const mm = parseFloat(await page.getByTestId('roi-size').first().getAttribute('data-value'));
  assert(near(mm, 50, 0.005), `half the reference line: ${mm} mm of 100`);
  assert(/reference line of 100 mm/.test(await page.getByTestId('measure-scale-source').textContent()), 'named');
  console.log(`   reference line ${px.toFixed(0)} px = 100 mm; a line half as long: ${mm.toFixed(2)} mm`);
  // An object of known size instead of a typed length: its standard size is typed for the user.
  const preset = page.getByTestId('reference-preset');
  assert((await preset.inputValue()) === '', 'a typed length is no preset');
  await preset.selectOption('card-long');
  assert((await page.getByTestId('reference-mm-input').inputValue()) === '85.60', 'the card\'s long side typed');
  const onCard = parseFloat(await page.getByTestId('roi-size').first().getAttribute('data-value'));
  assert(near(onCard, 42.8, 0.005), `half a bank card's 85.60 mm: ${onCard} mm`);
  assert(/reference line of 85\.6 mm/.test(await page.getByTestId('measure-scale-source').textContent()), 'named');
  await page.getByTestId('reference-mm-input').fill('297');
  assert((await preset.inputValue()) === 'a4-long', 'a typed 297 mm reads as the A4 sheet');
  console.log(`   bank card preset: the same line ${onCard.toFixed(2)} mm`);
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('a wrong model file is refused and the working model kept; a real one is used and remembered', async ({ context, url }) => {
  const { page, errors } = await openApp(context, `${url}?backend=cpu`);
  await page.locator('[data-testid=model-meta][data-loaded=true]').waitFor({ timeout: 60_000 });
  assert((await page.getByTestId('model-name').textContent()) === 'Bundled demo model', 'bundled first');
  const { bytes } = await fixture('marker');
  await upload(page, 'not-a-model.lise', 'application/octet-stream', bytes, 'model-import');
  const refused = await page.getByTestId('error-message').textContent({ timeout: 30_000 });
  assert(/not-a-model\.lise.*not imported as a model.*unchanged/s.test(refused), `message: ${refused}`);
  assert((await page.getByTestId('model-name').textContent()) === 'Bundled demo model', 'still the bundled model');
  const demo = await readFile(join(dist, 'models/demo.lise'));
  await upload(page, 'bridge-a.lise', 'application/octet-stream', demo, 'model-import');
  await page.getByTestId('model-name').filter({ hasText: 'bridge-a.lise' }).waitFor({ timeout: 30_000 });
  await upload(page, 'marker.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  const got = await textureEstimate(page);
  assert(Number.isFinite(got.value) && got.value > 0, `estimate with the imported model: ${got.value}`);
  await page.reload();
  await page.getByTestId('model-name').filter({ hasText: 'bridge-a.lise' }).waitFor({ timeout: 30_000 });
  await page.getByTestId('model-bundled').click();
  await page.getByTestId('model-name').filter({ hasText: 'Bundled demo model' }).waitFor({ timeout: 30_000 });
  console.log(`   imported model: estimate ${got.value} px/mm; remembered after a reload; refused file: ${refused.slice(0, 120)}…`);
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

/** CRC-32 of `buf` (PNG's chunk checksum). */
function crc32(buf) {
  let c = ~0;
  for (const b of buf) {
    c ^= b;
    for (let k = 0; k < 8; k++) c = (c >>> 1) ^ (0xedb88320 & -(c & 1));
  }
  return ~c >>> 0;
}

/** A PNG header (checksum mended) claiming 8900 × 8900 px of 16-bit RGBA, and no pixels. */
function deepPngHeader() {
  const ihdr = Buffer.alloc(17);
  ihdr.write('IHDR', 0, 'latin1');
  ihdr.writeUInt32BE(8900, 4);
  ihdr.writeUInt32BE(8900, 8);
  ihdr[12] = 16; // bit depth
  ihdr[13] = 6; // RGBA
  const crc = Buffer.alloc(4);
  crc.writeUInt32BE(crc32(ihdr));
  const len = Buffer.from([0, 0, 0, 13]);
  const iend = Buffer.from([0, 0, 0, 0, 0x49, 0x45, 0x4e, 0x44, 0xae, 0x42, 0x60, 0x82]);
  return Buffer.concat([Buffer.from([0x89, 0x50, 0x4e, 0x47, 0x0d, 0x0a, 0x1a, 0x0a]), len, ihdr, crc, iend]);
}

test('the hostile photos and model files the command line refuses are refused in the page too, which keeps working', async ({ context, url }) => {
  const { page, errors } = await openApp(context, `${url}?backend=cpu`);
  await page.locator('[data-testid=model-meta][data-loaded=true]').waitFor({ timeout: 60_000 });
  const { bytes } = await fixture('marker');
  await upload(page, 'survey-photo.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  const before = await scaleValue(page);
  // A JPEG cut in half with its end marker added back: lenient decoders paint the missing rows grey.
  const cut = Buffer.concat([bytes.subarray(0, bytes.length >> 1), Buffer.from([0xff, 0xd9])]);
  const photos = [
    ['cut-short.jpg', 'image/jpeg', cut, /cut short|truncated|damaged/],
    ['deep.png', 'image/png', deepPngHeader(), /MB|damaged|decode/],
  ];
  const said = [];
  for (const [name, type, buf, why] of photos) {
    await upload(page, name, type, buf);
    await page.waitForFunction((n) => document.querySelector('[data-testid="error-message"]')?.textContent.includes(n), name, { timeout: 60_000 });
    const text = await page.getByTestId('error-message').textContent();
    assert(why.test(text), `${name}: the error says why: "${text}"`);
    assert(Math.abs((await scaleValue(page)) - before) < 1e-9, `${name}: the earlier scale is still shown`);
    said.push(text.slice(0, 140));
  }
  const demo = await readFile(join(dist, 'models/demo.lise'));
  const flipped = Buffer.from(demo);
  for (let i = 0; i < 64; i++) flipped[flipped.length - 100_000 + i] ^= 0xa5;
  const models = [
    ['flipped.lise', flipped, /checksum/],
    ['padded.lise', Buffer.concat([demo, Buffer.alloc(1 << 20)]), /header declares/],
  ];
  for (const [name, buf, why] of models) {
    await upload(page, name, 'application/octet-stream', buf, 'model-import');
    await page.waitForFunction((n) => document.querySelector('[data-testid="error-message"]')?.textContent.includes(n), name, { timeout: 60_000 });
    const text = await page.getByTestId('error-message').textContent();
    assert(why.test(text), `${name}: the error says why: "${text}"`);
    assert((await page.getByTestId('model-name').textContent()) === 'Bundled demo model', `${name}: the bundled model kept`);
    said.push(text.slice(0, 140));
  }
  // Still working: the texture estimate runs with the bundled model.
  const got = await textureEstimate(page);
  assert(Number.isFinite(got.value) && got.value > 0, `estimate after the refusals: ${got.value}`);
  console.log(`   refused: ${said.join(' | ')}`);
  const pageErrors = errors.filter((e) => !/lise: analysis|lise: model/.test(e));
  assert(pageErrors.length === 0, `page errors: ${pageErrors.join(' | ')}`);
  await page.close();
});

// ---------------------------------------------------------------- inspections

/** Waits until the open inspection is saved with `rois` ROIs (the list shows it). */
async function saved(page, rois, timeout = 15_000) {
  await page.waitForFunction((n) => {
    const item = document.querySelector('[data-testid="inspection-item"].open');
    return item && new RegExp(`\\b${n} ROIs?\\b`).test(item.textContent);
  }, rois, { timeout });
}

/** Waits until the open inspection's name starts with `stem` (its photo was taken in). */
async function openedAs(page, stem) {
  await page.waitForFunction((s) =>
    document.querySelector('[data-testid="inspection-item"].open [data-testid="inspection-item-name"]')?.textContent.startsWith(s), stem, { timeout: 60_000 });
}

/** Draws a polyline through `at` (fractions of the shown photo); returns its mm as measured. */
async function drawPolyline(page, at) {
  await page.getByTestId('tool-polyline').click();
  // In view, whatever banner sits above it: clicks outside the viewport go nowhere.
  await page.getByTestId('photo-canvas').scrollIntoViewIfNeeded();
  const box = await page.getByTestId('photo-canvas').boundingBox();
  for (const [fx, fy] of at) await page.mouse.click(box.x + fx * box.width, box.y + fy * box.height);
  await page.keyboard.press('Enter');
  await page.getByTestId('roi-row').first().waitFor({ timeout: 5_000 });
  await page.getByTestId('tool-polyline').click();
  return parseFloat(await page.getByTestId('roi-size').last().getAttribute('data-value'));
}

/** The bytes of the download started by clicking `testid`. */
async function downloaded(page, testid) {
  const download = page.waitForEvent('download', { timeout: 60_000 });
  await page.getByTestId(testid).click();
  const d = await download;
  return { name: d.suggestedFilename(), bytes: Buffer.concat(await (await d.createReadStream()).toArray()) };
}

test('an inspection survives a reload: the same photo, polyline and mm, without drawing again', async ({ context, url }) => {
  const { page, errors } = await openApp(context, url);
  const { truth, bytes } = await fixture('marker');
  await upload(page, 'pier-3.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  const mm = await drawPolyline(page, [[0.1, 0.8], [0.35, 0.55], [0.7, 0.65]]);
  const name = await page.getByTestId('inspection-name').inputValue();
  assert(/^pier-3 \d{4}-\d\d-\d\d \d\d:\d\d$/.test(name), `default name "${name}"`);
  await saved(page, 1);
  const updated = () => page.locator('[data-testid="inspection-item"].open').getAttribute('data-updated');
  const written = await updated();
  await page.reload();
  await page.getByTestId('roi-row').first().waitFor({ timeout: 60_000 });
  await settled(page);
  // Reopened and left alone, it is not written again: its "updated" time stays.
  await page.waitForTimeout(1_500);
  assert((await updated()) === written, `reopening rewrote the inspection: updated ${written} → ${await updated()}`);
  const size = await page.getByTestId('photo-canvas').getAttribute('data-photo-size');
  assert(size === `${truth.width}x${truth.height}`, `the photo is back (${size})`);
  assert((await page.getByTestId('roi-row').count()) === 1, 'one ROI back');
  const again = parseFloat(await page.getByTestId('roi-size').first().getAttribute('data-value'));
  assert(Math.abs(again - mm) < 1e-9 * mm, `${again} mm after the reload, ${mm} before`);
  assert((await page.getByTestId('inspection-name').inputValue()) === name, 'same name');
  console.log(`   reopened after a reload: polyline ${again.toFixed(2)} mm (${mm.toFixed(2)} before)`);
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('a shape is described as a defect (type, name, note), kept through a reload and in the CSV', async ({ context, url }) => {
  const { page, errors } = await openApp(context, url);
  const { bytes } = await fixture('marker');
  await upload(page, 'abutment-1.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  await drawPolyline(page, [[0.1, 0.8], [0.4, 0.6]]);
  await saved(page, 1);
  assert((await page.getByTestId('defect-editor').count()) === 0, 'no editor before a shape is selected');
  // With a drawing tool in hand, a row still selects its shape (and puts the tool down).
  await page.getByTestId('tool-width').click();
  await page.getByTestId('roi-row').first().click();
  const kind = page.getByTestId('defect-type');
  assert((await kind.inputValue()) === 'crack', 'a crack-length polyline starts as a crack');
  const updated = () => page.locator('[data-testid="inspection-item"].open').getAttribute('data-updated');
  const before = await updated();
  const note = 'from the bearing, "wet", 2nd span';
  await kind.selectOption('corrosion_stain');
  await page.getByTestId('defect-name').fill('S-7');
  await page.getByTestId('defect-note').fill(note);
  const cell = async () => (await page.getByTestId('roi-defect').first().textContent()).trim();
  assert((await cell()) === 'Corrosion stain · S-7', `the table shows it: "${await cell()}"`);
  await page.waitForFunction((b) => document.querySelector('[data-testid="inspection-item"].open')?.getAttribute('data-updated') !== b, before);
  await page.waitForTimeout(500);
  await page.reload();
  await page.getByTestId('roi-row').first().waitFor({ timeout: 60_000 });
  await settled(page);
  assert((await cell()) === 'Corrosion stain · S-7', `after a reload: "${await cell()}"`);
  await page.getByTestId('roi-row').first().click();
  assert((await page.getByTestId('defect-type').inputValue()) === 'corrosion_stain', 'the type is back');
  assert((await page.getByTestId('defect-name').inputValue()) === 'S-7', 'the name is back');
  assert((await page.getByTestId('defect-note').inputValue()) === note, 'the note is back');
  const csv = (await downloaded(page, 'export-csv')).bytes.toString();
  const row = csv.split('\r\n')[1];
  assert(row.startsWith('1,S-7,corrosion_stain,polyline,') && row.endsWith(',"from the bearing, ""wet"", 2nd span"'), `csv row: ${row}`);
  console.log(`   described, reloaded and exported: ${row.slice(0, 40)}…${row.slice(-40)}`);
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('an inspection records its structure, location and, on request, the position; the list groups by structure', async ({ context, url }) => {
  const origin = new URL(url).origin;
  await context.grantPermissions(['geolocation'], { origin });
  await context.setGeolocation({ latitude: 46.5191, longitude: 6.5668, accuracy: 12 });
  const { page, errors } = await openApp(context, url);
  const marker = await fixture('marker');
  const blank = await fixture('blank');
  await upload(page, 'pier-3.jpg', 'image/jpeg', marker.bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  await saved(page, 0);
  assert(/^Made \d{4}-\d\d-\d\d \d\d:\d\d$/.test(await page.getByTestId('inspection-date').textContent()), 'its date and time');
  assert((await page.getByTestId('site-position').count()) === 0, 'no position unless asked for');
  await page.getByTestId('site-structure').fill('Bridge A12');
  await page.getByTestId('site-location').fill('Pier 3, north face');
  await page.getByTestId('site-position-add').click();
  await page.waitForFunction(() => document.querySelector('[data-testid="site-position"]')?.textContent.includes('46.51910, 6.56680 ± 12 m'));
  await page.waitForFunction(() => document.querySelector('[data-testid="inspection-item"].open')?.textContent.includes('Pier 3, north face'));
  // The next photo is of the same structure, not of the same element or place.
  const opened = (stem) => openedAs(page, stem);
  await upload(page, 'deck.jpg', 'image/jpeg', blank.bytes);
  await opened('deck');
  assert((await page.getByTestId('site-structure').inputValue()) === 'Bridge A12', 'the structure carries over');
  assert((await page.getByTestId('site-location').inputValue()) === '', 'the location does not');
  assert((await page.getByTestId('site-position-add').count()) === 1, 'nor the position');
  await upload(page, 'wall.jpg', 'image/jpeg', blank.bytes);
  await opened('wall');
  await page.getByTestId('site-structure').fill('');
  await page.waitForFunction(() => document.querySelectorAll('[data-testid="structure-group"]').length === 2);
  const groups = async () => page.getByTestId('structure-group').evaluateAll((gs) =>
    gs.map((g) => `${g.dataset.structure}: ${[...g.querySelectorAll('[data-testid="inspection-item-name"]')].map((n) => n.textContent.split(' ')[0]).join(',')}`));
  let seen = await groups();
  assert(seen.join(' | ') === 'Bridge A12: deck,pier-3 | No structure given: wall', `grouped: ${seen.join(' | ')}`);
  // After a reload, the first is reopened with all of it.
  await page.reload();
  await page.getByTestId('structure-group').first().waitFor({ timeout: 30_000 });
  seen = await groups();
  assert(seen.join(' | ') === 'Bridge A12: deck,pier-3 | No structure given: wall', `after a reload: ${seen.join(' | ')}`);
  await page.locator('[data-testid="inspection-item"]', { hasText: 'pier-3' }).getByTestId('inspection-open').click();
  await page.waitForFunction(() => document.querySelector('[data-testid="site-location"]')?.value === 'Pier 3, north face', null, { timeout: 60_000 });
  assert((await page.getByTestId('site-structure').inputValue()) === 'Bridge A12', 'structure back');
  assert((await page.getByTestId('site-position').textContent()).includes('46.51910, 6.56680 ± 12 m'), 'position back');
  const record = JSON.parse((await downloaded(page, 'export-json')).bytes.toString());
  assert(record.site.structure === 'Bridge A12' && record.site.position.latitude === 46.5191 && record.site.position.accuracy_m === 12,
    `exported site: ${JSON.stringify(record.site)}`);
  // Removed, it is gone from the record; refused, the page says why.
  await page.getByTestId('site-position-remove').click();
  await context.clearPermissions();
  await page.getByTestId('site-position-add').click();
  const why = page.getByTestId('site-position-error');
  await why.waitFor({ timeout: 40_000 });
  assert(/not allowed/.test(await why.textContent()), `refused: ${await why.textContent()}`);
  console.log(`   grouped: ${seen.join(' | ')}; refused position: ${await why.textContent()}`);
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('each change is kept at once: the page crashing 150 ms after a line is drawn loses nothing', async ({ context, url }) => {
  const { page } = await openApp(context, url);
  const { bytes } = await fixture('marker');
  await upload(page, 'crash-test.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  await saved(page, 0);
  const box = await page.getByTestId('photo-canvas').boundingBox();
  await page.getByTestId('tool-line').click();
  await page.mouse.click(box.x + 0.2 * box.width, box.y + 0.3 * box.height);
  await page.mouse.click(box.x + 0.6 * box.width, box.y + 0.5 * box.height);
  await page.getByTestId('roi-row').first().waitFor({ timeout: 5_000 });
  const mm = await roiMm(page);
  await page.waitForTimeout(150);
  // The renderer dies: no pagehide, no unload, nothing more runs.
  const crashed = new Promise((done) => page.once('crash', done));
  const cdp = await context.newCDPSession(page);
  cdp.send('Page.crash').catch(() => {});
  await crashed;
  const { page: again, errors } = await openApp(context, url);
  await again.getByTestId('roi-row').first().waitFor({ timeout: 60_000 });
  const back = await roiMm(again);
  console.log(`   after a crash 150 ms after drawing: the line is back, ${back.toFixed(3)} mm (${mm.toFixed(3)} before)`);
  assert(Math.abs(back - mm) < 1e-9 * mm, `${back} mm after the crash, ${mm} before`);
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await again.close();
});

test('the list shows kept inspections newest first, reopens one, and deletes after asking (gone after a reload)', async ({ context, url }) => {
  const { page, errors } = await openApp(context, url);
  const marker = await fixture('marker');
  const blank = await fixture('blank');
  await upload(page, 'first.jpg', 'image/jpeg', marker.bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  await drawPolyline(page, [[0.2, 0.2], [0.5, 0.5]]);
  await saved(page, 1);
  await page.getByTestId('inspection-name').fill('North pier');
  await page.waitForFunction(() => document.querySelector('[data-testid="inspection-item"].open')?.textContent.includes('North pier'));
  await upload(page, 'second.jpg', 'image/jpeg', blank.bytes);
  await page.getByTestId('no-marker').waitFor({ timeout: 60_000 });
  await saved(page, 0);
  const items = page.getByTestId('inspection-item');
  const names = await page.getByTestId('inspection-item-name').allTextContents();
  assert(names.length === 2 && names[0].startsWith('second') && names[1] === 'North pier', `newest first: ${names}`);
  assert(/0 ROIs · no scale/.test(await items.nth(0).textContent()), `second: ${await items.nth(0).textContent()}`);
  assert(/1 ROI · [\d.]+ px\/mm, marker/.test(await items.nth(1).textContent()), `first: ${await items.nth(1).textContent()}`);
  // Reopen the first: its photo and ROI come back.
  await items.nth(1).getByTestId('inspection-open').click();
  await page.getByTestId('roi-row').first().waitFor({ timeout: 60_000 });
  assert((await page.getByTestId('photo-canvas').getAttribute('data-photo-size')) === `${marker.truth.width}x${marker.truth.height}`, 'first photo');
  assert((await page.getByTestId('inspection-name').inputValue()) === 'North pier', 'its name');
  // Delete the second: it asks first; "Keep" keeps it.
  await items.nth(0).getByTestId('inspection-delete').click();
  await items.nth(0).getByTestId('inspection-keep').click();
  assert((await items.count()) === 2, 'kept');
  await items.nth(0).getByTestId('inspection-delete').click();
  await items.nth(0).getByTestId('inspection-confirm-delete').click();
  await page.waitForFunction(() => document.querySelectorAll('[data-testid="inspection-item"]').length === 1);
  await page.reload();
  await page.getByTestId('roi-row').first().waitFor({ timeout: 60_000 });
  assert((await page.getByTestId('inspection-item-name').allTextContents()).join() === 'North pier', 'only the first after a reload');
  // Deleting the open one leaves an empty app, also after a reload.
  await items.first().getByTestId('inspection-delete').click();
  await items.first().getByTestId('inspection-confirm-delete').click();
  await page.getByTestId('photo-canvas').waitFor({ state: 'detached', timeout: 5_000 });
  await page.waitForFunction(() => document.querySelectorAll('[data-testid="inspection-item"]').length === 0);
  await page.reload();
  await page.getByTestId('photo-input').waitFor({ state: 'attached' });
  await page.waitForTimeout(1500);
  assert((await page.getByTestId('photo-canvas').count()) === 0 && (await items.count()) === 0, 'empty after a reload');
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

/** The files of a tar archive, by path (ustar: name, prefix and an octal size). */
function untar(buf) {
  const files = {};
  const field = (h, from, len) => h.subarray(from, from + len).toString('latin1').replace(/\0[\s\S]*$/, '');
  for (let at = 0; at + 512 <= buf.length;) {
    const h = buf.subarray(at, at + 512);
    if (h.every((b) => b === 0)) break;
    const prefix = field(h, 345, 155);
    const path = (prefix ? `${prefix}/` : '') + field(h, 0, 100);
    const size = parseInt(field(h, 124, 12).trim(), 8);
    files[path] = buf.subarray(at + 512, at + 512 + size);
    at += 512 + Math.ceil(size / 512) * 512;
  }
  return files;
}

/** The record JSONs of a backup, by path, as text. */
function backupRecords(tar) {
  const files = untar(tar);
  return Object.fromEntries(Object.entries(files).filter(([p]) => p.startsWith('inspections/')).map(([p, b]) => [p, b.toString('utf8')]));
}

async function restoreBackup(page, name, buffer) {
  const before = await page.getByTestId('backup-status').textContent();
  await page.getByTestId('backup-input').setInputFiles({ name, mimeType: 'application/x-tar', buffer });
  await page.waitForFunction((b) => {
    const t = document.querySelector('[data-testid="backup-status"]')?.textContent ?? '';
    return t !== b && !t.startsWith('Reading');
  }, before, { timeout: 60_000 });
  return (await page.getByTestId('backup-status').textContent()).trim();
}

test('a backup of every inspection restores on another browser byte for byte, merges without duplicates, and a corrupt one changes nothing', async ({ browser, context, url }) => {
  const { page, errors } = await openApp(context, url);
  const marker = await fixture('marker');
  const blank = await fixture('blank');
  await upload(page, 'pier-3.jpg', 'image/jpeg', marker.bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  const mm = await drawPolyline(page, [[0.1, 0.8], [0.35, 0.55], [0.7, 0.65]]);
  await page.getByTestId('site-structure').fill('Bridge A12');
  await page.waitForFunction(() => document.querySelector('[data-testid="structure-group"]')?.dataset.structure === 'Bridge A12');
  await saved(page, 1);
  await upload(page, 'deck.png', 'image/png', blank.bytes);
  await page.getByTestId('no-marker').waitFor({ timeout: 60_000 });
  await saved(page, 0);
  await page.waitForTimeout(500);
  const storage = (await page.getByTestId('storage-status').textContent()).trim();
  assert(/On this device: [\d.]+ [kMG]B of [\d.]+ [kMG]B used; /.test(storage), `storage: ${storage}`);
  const { name, bytes: tar } = await downloaded(page, 'backup-export');
  assert(/^lise-backup-\d{4}-\d\d-\d\d-\d\d-\d\d\.tar$/.test(name), `backup name ${name}`);
  assert(tar.subarray(257, 262).toString('latin1') === 'ustar', 'a ustar archive');
  const files = untar(tar);
  const manifest = JSON.parse(files['lise-backup.json'].toString());
  assert(manifest.format === 'lise-backup' && manifest.inspections.length === 2, `manifest: ${JSON.stringify(manifest).slice(0, 200)}`);
  const pier = manifest.inspections.find((e) => e.name.startsWith('pier-3'));
  assert(Buffer.compare(files[pier.photo], marker.bytes) === 0, 'the photo is the file chosen, unchanged');
  // The system's tar reads it too.
  const { execFileSync } = await import('node:child_process');
  const { tmpdir } = await import('node:os');
  const tarPath = join(tmpdir(), name);
  await writeFile(tarPath, tar);
  const listed = execFileSync('tar', ['-tf', tarPath]).toString().trim().split('\n');
  assert(listed.length === 5 && listed[0] === 'lise-backup.json', `tar -tf: ${listed}`);
  const records = backupRecords(tar);

  // Another browser: nothing kept, then the backup restored.
  const other = await browser.newContext({ viewport: { width: 1280, height: 800 } });
  try {
    const { page: there, errors: thereErrors } = await openApp(other, url);
    await there.getByTestId('backup-panel').waitFor({ timeout: 10_000 });
    let said = await restoreBackup(there, name, tar);
    assert(said === `Restored from “${name}”: 2 added.`, `restore: ${said}`);
    await there.waitForFunction(() => document.querySelectorAll('[data-testid="inspection-item"]').length === 2);
    const again = backupRecords((await downloaded(there, 'backup-export')).bytes);
    assert(JSON.stringify(Object.keys(again).sort()) === JSON.stringify(Object.keys(records).sort()), 'the same inspections');
    for (const [p, text] of Object.entries(records)) assert(again[p] === text, `${p} differs after the restore`);
    // Reopened, it measures as it did.
    await there.locator('[data-testid="inspection-item"]', { hasText: 'pier-3' }).getByTestId('inspection-open').click();
    await there.getByTestId('roi-row').first().waitFor({ timeout: 60_000 });
    const back = parseFloat(await there.getByTestId('roi-size').first().getAttribute('data-value'));
    assert(Math.abs(back - mm) < 1e-9 * mm, `${back} mm restored, ${mm} before`);
    // Twice: nothing duplicated.
    said = await restoreBackup(there, name, tar);
    assert(said === `Restored from “${name}”: 0 added, 2 already here.`, `again: ${said}`);
    assert((await there.getByTestId('inspection-item').count()) === 2, 'no duplicates');
    // Changed here, then the older backup restored: both versions kept, the newer keeps its place.
    await settled(there);
    await there.getByTestId('inspection-name').fill('Pier 3 after repair');
    await there.waitForFunction(() => document.querySelector('[data-testid="inspection-item"].open')?.textContent.includes('Pier 3 after repair'));
    await there.waitForTimeout(500);
    said = await restoreBackup(there, name, tar);
    assert(said === `Restored from “${name}”: 0 added, 1 already here, 1 changed on both sides: both versions kept.`, `conflict: ${said}`);
    await there.waitForFunction(() => document.querySelectorAll('[data-testid="inspection-item"]').length === 3);
    const names = await there.getByTestId('inspection-item-name').allTextContents();
    assert(names.includes('Pier 3 after repair') && names.some((n) => /^pier-3 .* \(version of .*\)$/.test(n)), `names: ${names}`);
    // A damaged backup and a photo are refused by name and reason; nothing changes.
    const damaged = Buffer.from(tar);
    damaged[512 + 40] ^= 0x01;
    said = await restoreBackup(there, 'damaged.tar', damaged);
    assert(/^“damaged\.tar” is not a LISE backup that can be read: .+\. Nothing was changed\.$/.test(said), `damaged: ${said}`);
    said = await restoreBackup(there, 'photo.tar', marker.bytes);
    assert(/^“photo\.tar” is not a LISE backup that can be read: the header at byte 0 is damaged/.test(said), `photo: ${said}`);
    const cut = tar.subarray(0, tar.length - 4096);
    said = await restoreBackup(there, 'cut.tar', cut);
    assert(/cut short|ends inside a header/.test(said), `cut: ${said}`);
    assert((await there.getByTestId('inspection-item').count()) === 3, 'nothing changed by refused files');
    const unchanged = backupRecords((await downloaded(there, 'backup-export')).bytes);
    assert(Object.keys(unchanged).length === 3, 'still three');
    await there.getByTestId('storage-persist').click();
    await there.waitForFunction(() => /for good|did not grant/.test(document.querySelector('[data-testid="backup-status"]')?.textContent ?? ''));
    console.log(`   ${tar.length} byte backup of 2 restored elsewhere byte for byte; ${said.slice(0, 80)}…; persist: ${(await there.getByTestId('backup-status').textContent()).trim()}`);
    assert(thereErrors.length === 0, `page errors there: ${thereErrors.join(' | ')}`);
  } finally {
    await other.close();
  }
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('the same crack in two inspections of a structure, named alike, shows its history with the change and its range', async ({ context, url }) => {
  const { page, errors } = await openApp(context, url);
  const { bytes } = await fixture('marker');
  const opened = (stem) => openedAs(page, stem);
  const nameFirstRow = async (name) => {
    await page.getByTestId('roi-row').first().click();
    await page.getByTestId('defect-name').fill(name);
  };
  await upload(page, 'pier-3-last-year.jpg', 'image/jpeg', bytes);
  await opened('pier-3-last-year');
  await page.getByTestId('site-structure').fill('Bridge A12');
  const before = await drawPolyline(page, [[0.2, 0.5], [0.4, 0.52]]);
  await nameFirstRow('C-7');
  await page.getByTestId('defect-history').waitFor({ timeout: 5_000 });
  assert(/No earlier inspection of Bridge A12 has a shape named C-7/.test(await page.getByTestId('defect-history').textContent()), 'nothing earlier yet');
  await saved(page, 1);
  await page.waitForFunction(() => document.querySelector('[data-testid="inspection-item"].open')?.textContent.includes('1 ROI'));
  await page.waitForTimeout(500);
  // A year on: the same wall, the crack longer, named as before (case aside).
  await upload(page, 'pier-3-this-year.jpg', 'image/jpeg', bytes);
  await opened('pier-3-this-year');
  assert((await page.getByTestId('site-structure').inputValue()) === 'Bridge A12', 'the same structure');
  const after = await drawPolyline(page, [[0.2, 0.5], [0.7, 0.55]]);
  await nameFirstRow('c-7');
  const length = page.locator('[data-testid="history-series"][data-quantity="length"]');
  await page.waitForFunction(() => document.querySelectorAll('[data-quantity="length"] [data-testid="history-row"]').length === 2, null, { timeout: 15_000 });
  const change = (await length.getByTestId('history-change').textContent()).trim();
  const m = /^Length \+([\d.]+) mm \(([+−][\d.]+)…([+−][\d.]+)\): grown beyond the measurements' ranges$/.exec(change);
  assert(m, `change: ${change}`);
  assert(Math.abs(Number(m[1]) - (after - before)) < 0.01, `+${m[1]} mm stated, ${(after - before).toFixed(2)} measured`);
  assert((await length.locator('svg.history-chart circle').count()) === 2, 'a chart of both');
  const rows = await length.getByTestId('history-row').allTextContents();
  assert(rows.every((r) => r.includes('marker ARUCO_ORIGINAL')), `scale sources: ${rows}`);
  // The report of this year's inspection carries the crack's history.
  await page.getByTestId('report-open').click();
  const history = page.locator('[data-testid="report-defect-history"][data-name="c-7"]');
  await history.waitFor({ timeout: 60_000 });
  const reported = history.locator('[data-testid="history-series"][data-quantity="length"]');
  assert((await reported.getByTestId('history-change').textContent()).trim() === change, 'the report states the same change');
  assert((await reported.locator('svg.history-chart circle').count()) === 2, 'the report charts both');
  assert((await reported.getByTestId('history-row').count()) === 2, 'the report tables both');
  await page.getByTestId('report-close').click();
  console.log(`   C-7: ${before.toFixed(1)} → ${after.toFixed(1)} mm; ${change}; in the report too`);
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

/** Every image of a fixture, one per scene, in scene order, with its truth. */
async function fixtures_of(name) {
  const dir = join(fixtures, name);
  const scenes = (await readdir(dir, { withFileTypes: true })).filter((e) => e.isDirectory()).map((e) => e.name).sort();
  const out = [];
  for (const scene of scenes) {
    const image = await findImage(join(dir, scene));
    out.push({ image, truth: JSON.parse(await readFile(image.replace(/\.(jpe?g|png)$/i, '.json'), 'utf8')), bytes: await readFile(image) });
  }
  return out;
}

/** How many rows the device keeps in IndexedDB store `store`. */
async function rowsKept(page, store) {
  return page.evaluate((store) => new Promise((resolve, reject) => {
    const open = indexedDB.open('lise');
    open.onerror = () => reject(open.error);
    open.onsuccess = () => {
      const db = open.result;
      const count = db.transaction(store).objectStore(store).count();
      count.onsuccess = () => { resolve(count.result); db.close(); };
      count.onerror = () => reject(count.error);
    };
  }), store);
}

/**
 * Each model's per-photo error (`lise evaluate`, patches aggregated by their
 * median) on the held-out scenes of fixture survey `name` (one 40 mm marker a
 * photo), labelled and cut as the demo model's patches are.
 */
async function evaluatedOnOtherPhotos(name, models) {
  const run = promisify(execFile);
  const dir = join(tmpdir(), `lise-e2e-${process.pid}-${name}`);
  await mkdir(dir, { recursive: true });
  const labels = join(dir, 'labels.csv');
  await run(liseBin, ['label', join(fixtures, name), '--marker-mm', '40', '--out', labels]);
  await run(liseBin, ['patches', '--labels', labels, '--out', join(dir, 'patches'), '--patch-px', '300', '--out-px', '128',
    '--train-per-bin', '2', '--validation-per-bin', '1', '--test-per-photo', '30']);
  const out = [];
  for (const [i, model] of models.entries()) {
    const reportDir = join(dir, `report-${i}`);
    await run(liseBin, ['evaluate', '--model', model, '--patches', join(dir, 'patches'), '--out', reportDir]);
    out.push(JSON.parse(await readFile(join(reportDir, 'accuracy.json'), 'utf8')).model.per_image_median);
  }
  return out;
}

const examplesKept = (page) => rowsKept(page, 'examples');
const featuresKept = (page) => rowsKept(page, 'features');

test('calibrated on three marker photos of a structure the model reads high, a marker-free photo of it reads closer to the truth; undone at a tap; kept through a reload; the examples go with their photos', async ({ context, url }) => {
  const { page, errors } = await openApp(context, `${url}?backend=cpu`);
  await page.getByTestId('marker-mm-input').fill('40');
  const photos = await fixtures_of('site');
  const [bare] = await fixtures_of('site-blank');
  assert(photos.length === 3, `three marker photos: ${photos.length}`);
  for (const [i, photo] of photos.entries()) {
    await upload(page, `asphalt-${i + 1}.jpg`, 'image/jpeg', photo.bytes);
    await openedAs(page, `asphalt-${i + 1}`);
    await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
    if (i === 0) await page.getByTestId('site-structure').fill('Car park B');
    await page.waitForFunction((n) => document.querySelector('[data-testid="structure-group"][data-structure="Car park B"]')
      ?.querySelectorAll('[data-testid="inspection-item"]').length === n, i + 1);
  }
  const card = page.getByTestId('calibration');
  assert(/3 inspections of “Car park B”/.test(await page.getByTestId('calibration-photos').textContent()), await card.textContent());
  await page.getByTestId('calibrate').click();
  const result = page.getByTestId('calibration-result');
  await result.waitFor({ timeout: 180_000 });
  const said = await result.textContent();
  const factor = parseFloat(await result.getAttribute('data-factor'));
  assert((await result.getAttribute('data-used')) === 'true' && factor < 1, `the correction is earned and lowers the reading: ${await card.textContent()}`);
  assert(/^Texture reads \d+ % high on this structure: corrected ×0\.\d{3} from 3 photos \(\d+ examples\); on each photo left out in turn the error falls from [\d.]+ % to [\d.]+ %\.$/.test(said), said);
  assert((await examplesKept(page)) === 3, `examples kept for each photo: ${await examplesKept(page)}`);

  // A marker-free photo of the same structure: its estimate comes corrected, and named so.
  await upload(page, 'asphalt-bare.jpg', 'image/jpeg', bare.bytes);
  await openedAs(page, 'asphalt-bare');
  await page.getByTestId('no-marker').waitFor({ timeout: 60_000 });
  const corrected = await textureEstimate(page);
  const value = page.getByTestId('texture-value');
  const correctedValue = parseFloat(await value.getAttribute('data-value'));
  const note = await page.getByTestId('texture-correction').textContent();
  assert(note.startsWith(`Corrected ×${factor.toFixed(3)} for “Car park B” (3 photos): the model read`), note);
  const truth = bare.truth.px_per_mm;
  const raw = correctedValue / factor;
  const err = (v) => Math.abs(v / truth - 1) * 100;
  assert(err(correctedValue) < err(raw), `corrected ${correctedValue.toFixed(3)} against the model's ${raw.toFixed(3)}, truth ${truth.toFixed(3)}`);
  assert(/corrected ×0\.\d{3} for “Car park B”/.test(await page.getByTestId('measure-scale-source').textContent()), 'the scale names the correction');

  // Undone: the model's own reading again, at once.
  await page.getByTestId('calibration-undo').click();
  await page.waitForFunction((v) => parseFloat(document.querySelector('[data-testid="texture-value"]').dataset.value) !== v, correctedValue);
  const undone = parseFloat(await value.getAttribute('data-value'));
  assert(near(undone, raw, 1e-9), `undone: ${undone} against ${raw}`);
  assert((await page.getByTestId('texture-correction').count()) === 0, 'no correction named');
  assert(/Correction undone/.test(await page.getByTestId('calibration-status').textContent()), 'said so');

  // Again, from the examples kept (the photos are not cut again); kept through a reload.
  await page.getByTestId('calibrate').click();
  await page.waitForFunction(() => document.querySelector('[data-testid="calibration-result"]')?.dataset.used === 'true', null, { timeout: 120_000 });
  assert(near(parseFloat(await result.getAttribute('data-factor')), factor, 1e-12), 'the same correction');
  await page.waitForFunction((v) => Math.abs(parseFloat(document.querySelector('[data-testid="texture-value"]').dataset.value) - v) < 1e-9 * v, correctedValue);
  await page.waitForTimeout(500);
  await page.reload();
  await page.getByTestId('calibration-result').waitFor({ timeout: 60_000 });
  await page.getByTestId('texture-correction').waitFor({ timeout: 60_000 });
  assert(near(parseFloat(await value.getAttribute('data-value')), correctedValue, 1e-9), 'the reopened estimate is the corrected one');

  // Deleting a photo's inspection deletes its examples.
  const first = page.locator('[data-testid="inspection-item"]', { hasText: 'asphalt-1' });
  await first.getByTestId('inspection-delete').click();
  await first.getByTestId('inspection-confirm-delete').click();
  await page.waitForFunction(() => document.querySelectorAll('[data-testid="inspection-item"]').length === 3);
  assert((await examplesKept(page)) === 2, `examples after a delete: ${await examplesKept(page)}`);
  console.log(`   ${said}`);
  console.log(`   marker-free photo: truth ${truth.toFixed(3)} px/mm, model ${raw.toFixed(3)} (${err(raw).toFixed(1)} %), corrected ${correctedValue.toFixed(3)} (${err(correctedValue).toFixed(1)} %); ${corrected.backend}`);
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

/** Uploads the three site photos as inspections of `structure`. */
async function siteInspections(page, structure, count = 3) {
  const photos = await fixtures_of('site');
  for (const [i, photo] of photos.slice(0, count).entries()) {
    await upload(page, `${structure}-${i + 1}.jpg`, 'image/jpeg', photo.bytes);
    await openedAs(page, `${structure}-${i + 1}`);
    await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
    if (i === 0) await page.getByTestId('site-structure').fill(structure);
    await page.waitForFunction(([s, n]) => document.querySelector(`[data-testid="structure-group"][data-structure="${s}"]`)
      ?.querySelectorAll('[data-testid="inspection-item"]').length === n, [structure, i + 1]);
  }
}

test('tuned to a structure on three marker photos, resumed after a reload in the middle: a marker-free photo reads closer, named by the tuned model, and the exported model reads the same natively and passes lise evaluate', async ({ context, url }) => {
  assert(liseBin, 'run.mjs needs --lise BIN to read the exported model natively');
  const { page, errors } = await openApp(context, `${url}?backend=cpu`);
  await page.getByTestId('marker-mm-input').fill('40');
  // Every photo of the site fixture (three in CI; a bigger set measures the time to tune).
  const n = (await fixtures_of('site')).length;
  await siteInspections(page, 'Car park T', n);
  const [bare] = await fixtures_of('site-blank');
  const started = Date.now();
  await page.getByTestId('tune').click();
  // The first photo's features kept, the second under way: a reload now.
  await page.waitForFunction((n) => new RegExp(`Reading the examples of photo 2 of ${n}`).test(document.querySelector('[data-testid="tune-status"]')?.textContent ?? ''), n, { timeout: 180_000 });
  assert((await featuresKept(page)) >= 1, 'features kept before the reload');
  await page.reload();
  const result = page.getByTestId('tune-result');
  await result.waitFor({ timeout: 600_000 });
  const seconds = (Date.now() - started) / 1000;
  const said = await result.textContent();
  assert(parseInt(await result.getAttribute('data-reused'), 10) >= 1, `resumed from the kept features: ${await page.getByTestId('tuning').textContent()}`);
  assert((await result.getAttribute('data-used')) === 'true', `the tuning is earned: ${said}`);
  assert(new RegExp(`^Tuned to this structure on ${n} photos \\(\\d+ examples\\): on each photo left out in turn the error falls from [\\d.]+ % to [\\d.]+ %\\.$`).test(said), said);
  assert((await featuresKept(page)) === n, `features kept for each photo: ${await featuresKept(page)}`);
  const tunedName = await result.getAttribute('data-model');
  assert(tunedName === 'demo-Car-park-T.lise', tunedName);

  // A marker-free photo of the structure: read by the tuned model, and closer to the truth.
  await upload(page, 'bare.jpg', 'image/jpeg', bare.bytes);
  await openedAs(page, 'bare');
  await page.getByTestId('no-marker').waitFor({ timeout: 60_000 });
  await page.getByTestId('site-structure').fill('Car park T');
  await page.getByTestId('tune-result').waitFor({ timeout: 30_000 });
  await textureEstimate(page);
  const tuned = parseFloat(await page.getByTestId('texture-value').getAttribute('data-value'));
  assert((await page.getByTestId('texture-model').textContent()) === `Read by ${tunedName}.`, await page.getByTestId('texture-model').textContent());

  // Exported: the native estimator reads the same file to the same scale.
  const download = page.waitForEvent('download');
  await page.getByTestId('tune-export').click();
  const file = join(tmpdir(), `lise-e2e-${process.pid}-${tunedName}`);
  await (await download).saveAs(file);
  const photoFile = join(tmpdir(), `lise-e2e-${process.pid}-bare.jpg`);
  await writeFile(photoFile, bare.bytes);
  const { stdout } = await promisify(execFile)(liseBin, ['estimate', '--json', '--model', file, photoFile]);
  const native = JSON.parse(stdout.trim().split('\n').pop()).px_per_mm;
  assert(Math.abs(native / tuned - 1) < 1e-3, `native ${native} against the browser's ${tuned}`);
  // `lise evaluate` takes it too: on other marker photos of the structure it reads closer than the model it came from.
  const [tunedCheck, demoCheck] = await evaluatedOnOtherPhotos('site-check', [file, join(dist, 'models', 'demo.lise')]);
  assert(tunedCheck.count >= 1 && tunedCheck.count === demoCheck.count, `photos evaluated: ${tunedCheck.count}, ${demoCheck.count}`);
  assert(tunedCheck.mean_abs_pct < demoCheck.mean_abs_pct, `lise evaluate: tuned ${tunedCheck.mean_abs_pct} % against the model's ${demoCheck.mean_abs_pct} %`);
  console.log(`   lise evaluate of the exported model on ${tunedCheck.count} other marker photos: ${tunedCheck.mean_abs_pct.toFixed(1)} % per photo, the model it came from ${demoCheck.mean_abs_pct.toFixed(1)} %`);

  // Set aside: the model as it is, again, and farther from the truth.
  await page.getByTestId('tune-undo').click();
  await page.getByTestId('tune-status').waitFor();
  await textureEstimate(page);
  const raw = parseFloat(await page.getByTestId('texture-value').getAttribute('data-value'));
  assert((await page.getByTestId('texture-model').textContent()) === 'Read by demo.lise.', 'the model in use again');
  const truth = bare.truth.px_per_mm;
  const err = (v) => Math.abs(v / truth - 1) * 100;
  assert(err(tuned) < err(raw), `tuned ${tuned.toFixed(3)} against the model's ${raw.toFixed(3)}, truth ${truth.toFixed(3)}`);
  const workerMb = await Promise.all(page.workers().map((w) => w.evaluate(() => self.liseMemory?.buffer.byteLength ?? 0)))
    .then((sizes) => Math.max(0, ...sizes) / 2 ** 20);
  console.log(`   ${said} (${seconds.toFixed(0)} s with a reload; the worker's wasm memory ${workerMb.toFixed(0)} MiB at the end)`);
  console.log(`   marker-free photo: truth ${truth.toFixed(3)} px/mm, model ${raw.toFixed(3)} (${err(raw).toFixed(1)} %), tuned ${tuned.toFixed(3)} (${err(tuned).toFixed(1)} %), native ${native.toFixed(4)}`);
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('a cancelled tuning, and one from a single photo, leave the model in use as it is', async ({ context, url }) => {
  const { page, errors } = await openApp(context, `${url}?backend=cpu`);
  await page.getByTestId('marker-mm-input').fill('40');
  await siteInspections(page, 'Pier K', 2);
  await page.getByTestId('tune').click();
  await page.getByTestId('tune-cancel').click();
  await page.waitForFunction(() => /Tuning cancelled: the model in use is unchanged\./.test(document.querySelector('[data-testid="tune-status"]')?.textContent ?? ''), null, { timeout: 180_000 });
  assert((await page.getByTestId('tune-result').count()) === 0, 'no tuning kept');
  await textureEstimate(page);
  assert((await page.getByTestId('texture-model').textContent()) === 'Read by demo.lise.', 'the model in use');

  // One photo of another structure: nothing to check a tuning on.
  await siteInspections(page, 'Pier L', 1);
  await page.getByTestId('tune').click();
  const result = page.getByTestId('tune-result');
  await result.waitFor({ timeout: 180_000 });
  assert((await result.getAttribute('data-used')) === 'false', 'not used');
  assert(/^Tuning needs at least 2 photos with the marker/.test(await result.textContent()), await result.textContent());
  assert((await page.getByTestId('tune-export').count()) === 0, 'nothing to export');
  await textureEstimate(page);
  assert((await page.getByTestId('texture-model').textContent()) === 'Read by demo.lise.', 'the model in use');
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('a report of the inspection prints to a PDF alone: the annotated photo, the scale and how it was found, each defect with type, size, range and note', async ({ context, url }) => {
  const { page, errors } = await openApp(context, url);
  const { truth, bytes } = await fixture('marker');
  await upload(page, 'pier-3.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  await page.getByTestId('site-structure').fill('Bridge A12');
  await page.getByTestId('site-location').fill('Pier 3, north face');
  await drawPolyline(page, [[0.1, 0.8], [0.35, 0.55], [0.7, 0.65]]);
  await page.getByTestId('roi-row').first().click();
  await page.getByTestId('defect-name').fill('C-1');
  await page.getByTestId('defect-note').fill('runs from the bearing seat');
  await saved(page, 1);
  await page.getByTestId('report-open').click();
  const report = page.getByTestId('report');
  await report.waitFor({ timeout: 60_000 });
  await page.waitForFunction(() => { const i = document.querySelector('.report-photo'); return i && i.complete && i.naturalWidth > 0; });
  const natural = await page.locator('.report-photo').evaluate((i) => [i.naturalWidth, i.naturalHeight]);
  assert(natural[0] === truth.width && natural[1] >= truth.height, `the annotated photo at full size: ${natural}`);
  const scale = (await page.getByTestId('report-scale').textContent()).trim();
  assert(/^[\d.]+ px\/mm, from the marker ARUCO_ORIGINAL #\d+, of 94 mm\.$/.test(scale), `scale: ${scale}`);
  assert((await page.getByTestId('report-site').textContent()) === 'Bridge A12 · Pier 3, north face', 'the site');
  const row = (await page.getByTestId('report-row').first().textContent()).trim();
  assert(/^1Crack · C-1polyline[\d.]+ mm \([\d.]+–[\d.]+\).*runs from the bearing seat$/.test(row), `row: ${row}`);
  const pdf = await page.pdf({ format: 'A4', printBackground: true });
  const { execFileSync } = await import('node:child_process');
  const { tmpdir } = await import('node:os');
  const dir = join(tmpdir(), `lise-report-${process.pid}`);
  await mkdir(dir, { recursive: true });
  await writeFile(join(dir, 'report.pdf'), pdf);
  const info = execFileSync('pdfinfo', [join(dir, 'report.pdf')]).toString();
  const pages = Number(/Pages:\s+(\d+)/.exec(info)[1]);
  assert(pages === 1, `a one-shape report fits one A4 page: ${pages} pages`);
  assert(/Page size:\s+59[45][\d.]* x 84[12][\d.]* pts \(A4\)/.test(info), `A4: ${info}`);
  // Its words, wherever the page wraps them.
  const text = execFileSync('pdftotext', [join(dir, 'report.pdf'), '-']).toString().replace(/\s+/g, ' ');
  for (const want of ['pier-3', 'Bridge A12 · Pier 3, north face', 'px/mm, from the marker', 'Crack · C-1', 'runs from the bearing seat']) {
    assert(text.includes(want), `the PDF says “${want}”:\n${text.slice(0, 600)}`);
  }
  for (const not of ['Inspections on this device', 'Restore a backup', 'Take photo']) assert(!text.includes(not), `the page behind is printed too (“${not}”)`);
  execFileSync('pdftoppm', ['-png', '-r', '96', '-f', '1', '-l', '1', '-singlefile', join(dir, 'report.pdf'), join(dir, 'page-1')]);
  const png = await readFile(join(dir, 'page-1.png'));
  const [w, h] = [png.readUInt32BE(16), png.readUInt32BE(20)];
  assert(Math.abs(h / w - Math.SQRT2) < 0.01, `page 1 is A4-shaped: ${w}×${h}`);
  if (shots) await mkdir(shots, { recursive: true }).then(() => writeFile(join(shots, 'report-page-1.png'), png));
  console.log(`   report PDF: ${pdf.length} bytes, ${pages} page (A4); page 1 rendered ${w}×${h}; scale line: ${scale}`);
  await page.getByTestId('report-close').click();
  await report.waitFor({ state: 'detached', timeout: 5_000 });
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('Export JSON writes the inspection in its documented, versioned schema (no photo bytes)', async ({ context, url }) => {
  const { page, errors } = await openApp(context, url);
  const { truth, bytes } = await fixture('marker');
  await upload(page, 'pier-3.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  const mm = await drawPolyline(page, [[0.1, 0.8], [0.35, 0.55], [0.7, 0.65]]);
  const { name, bytes: file } = await downloaded(page, 'export-json');
  assert(name.endsWith('.json'), `file name ${name}`);
  const j = JSON.parse(file.toString('utf8'));
  assert(j.format === 'lise-inspection' && j.version === 1, `format ${j.format} v${j.version}`);
  assert(j.photo.name === 'pier-3.jpg' && j.photo.width === truth.width && j.photo.height === truth.height, `photo ${JSON.stringify(j.photo)}`);
  assert(j.photo.bytes === bytes.length && j.photo.type === 'image/jpeg', `photo file ${JSON.stringify(j.photo)}`);
  assert(j.rois.length === 1 && j.rois[0].kind === 'polyline' && j.rois[0].points.length === 3, `rois ${JSON.stringify(j.rois)}`);
  assert(j.results.length === 1 && Math.abs(j.results[0].value - mm) < 1e-9 * mm && j.results[0].unit === 'millimetre', `results ${JSON.stringify(j.results)}`);
  assert(j.scale.choice === 'marker' && j.scale.source.kind === 'marker' && j.scale.px_per_mm > 0, `scale ${JSON.stringify(j.scale)}`);
  assert(j.analysis.markers.length === 1 && j.marker_mm === 94, `marker ${j.marker_mm} mm, ${j.analysis.markers.length} found`);
  assert(typeof j.id === 'string' && j.created_ms > 0 && j.updated_ms >= j.created_ms, 'id and times');
  assert(file.length < 20_000, `no photo inside (${file.length} bytes)`);
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('Export annotated PNG gives a PNG of the photo\'s size with the ROI drawn', async ({ context, url }) => {
  const { page, errors } = await openApp(context, url);
  const { truth, bytes } = await fixture('marker');
  await upload(page, 'pier-3.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  await drawPolyline(page, [[0.1, 0.5], [0.9, 0.5]]);
  const { name, bytes: png } = await downloaded(page, 'export-png');
  assert(name.endsWith('.png'), `file name ${name}`);
  assert(png.subarray(1, 4).toString('latin1') === 'PNG' && png.subarray(12, 16).toString('latin1') === 'IHDR', 'a PNG');
  const [w, h] = [png.readUInt32BE(16), png.readUInt32BE(20)];
  assert(w === truth.width && h === truth.height, `PNG ${w}×${h}, photo ${truth.width}×${truth.height}`);
  // On the line, the ROI colour (amber).
  const px = await page.evaluate(async (b64) => {
    const bitmap = await createImageBitmap(new Blob([Uint8Array.from(atob(b64), (c) => c.charCodeAt(0))]));
    const c = new OffscreenCanvas(bitmap.width, bitmap.height).getContext('2d');
    c.drawImage(bitmap, 0, 0);
    return [...c.getImageData(Math.round(bitmap.width * 0.6), Math.round(bitmap.height * 0.5), 1, 1).data];
  }, png.toString('base64'));
  assert(px[0] > 200 && px[2] < 80, `pixel on the line ${px}`);
  console.log(`   annotated PNG ${w}×${h}, ${(png.length / 1e6).toFixed(1)} MB`);
  assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
  await page.close();
});

test('nothing leaves the page: every request of a visit (open, measure, estimate, export, reload offline) stays on its origin', async ({ context, url }) => {
  const origin = new URL(url).origin;
  const requests = [];
  const record = (r) => requests.push(r.url());
  context.on('request', record);
  try {
    const { page, errors } = await openApp(context, `${url}?backend=cpu`);
    const { bytes } = await fixture('marker');
    await upload(page, 'visit.jpg', 'image/jpeg', bytes);
    await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
    await settled(page);
    await textureEstimate(page);
    await drawPolyline(page, [[0.2, 0.3], [0.5, 0.4], [0.7, 0.6]]);
    await downloaded(page, 'export-json');
    await downloaded(page, 'export-png');
    // Offline needs the service worker in charge of the page first.
    await page.waitForFunction(() => navigator.serviceWorker.controller !== null, null, { timeout: 60_000 });
    await context.setOffline(true);
    try {
      await page.reload();
      await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
    } finally {
      await context.setOffline(false);
    }
    const foreign = requests.filter((u) => !u.startsWith('data:') && !u.startsWith('blob:') && new URL(u).origin !== origin);
    console.log(`   ${requests.length} requests, ${new Set(requests.map((u) => u.split('?')[0])).size} distinct, ${foreign.length} to another origin`);
    assert(requests.length > 5, `the recorder saw the visit: ${requests.length} requests`);
    assert(foreign.length === 0, `requests to another origin: ${foreign.join(', ')}`);
    assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
    await page.close();
  } finally {
    context.off('request', record);
  }
});

test('a full quota is shown and loses nothing; without IndexedDB the app says work is kept for this visit only', async ({ context, url }) => {
  const { page, errors } = await openApp(context, url);
  const { bytes } = await fixture('marker');
  await page.evaluate(() => {
    IDBObjectStore.prototype.put = function () { throw new DOMException('The quota has been exceeded.', 'QuotaExceededError'); };
  });
  await upload(page, 'pier-3.jpg', 'image/jpeg', bytes);
  await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  // The first write (the new inspection) fails at once; the work goes on.
  await page.getByTestId('error-message').filter({ hasText: 'QuotaExceededError' }).waitFor({ timeout: 10_000 });
  const mm = await drawPolyline(page, [[0.1, 0.8], [0.7, 0.65]]);
  const text = await page.getByTestId('error-message').textContent();
  assert(/could not be kept on the device/.test(text), `message: ${text}`);
  assert((await page.getByTestId('roi-row').count()) === 1, 'the ROI is still there');
  assert(parseFloat(await page.getByTestId('roi-size').first().getAttribute('data-value')) === mm, 'and its size');
  assert((await page.getByTestId('export-json').isEnabled()), 'and can be exported');
  await page.close();

  const { page: plain } = await openApp(context, url);
  await plain.close();
  await context.addInitScript(() => { Object.defineProperty(window, 'indexedDB', { value: undefined }); });
  const { page: none } = await openApp(context, url);
  await none.getByTestId('inspections-memory-only').waitFor({ timeout: 10_000 });
  await upload(none, 'pier-3.jpg', 'image/jpeg', bytes);
  await none.getByTestId('scale-value').waitFor({ timeout: 60_000 });
  await drawPolyline(none, [[0.1, 0.8], [0.7, 0.65]]);
  await saved(none, 1);
  const pageErrors = errors.filter((e) => !/QuotaExceeded/.test(e));
  assert(pageErrors.length === 0, `page errors: ${pageErrors.join(' | ')}`);
  await none.close();
});

pwaTests(test, { openApp, upload, fixture, assert, settled, saved, textureEstimate });

// ---------------------------------------------------------------- run

const server = await startServer(dist);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM ?? '/usr/bin/chromium',
  headless: true,
  args: CHROMIUM_ARGS,
});
let passed = 0;
let failed = 0;
try {
  for (const t of tests.filter((t) => !only || only.test(t.name))) {
    const context = await browser.newContext({ viewport: { width: 1280, height: 800 } });
    const started = Date.now();
    try {
      await t.fn({ browser, context, url: server.url });
      passed++;
      console.log(`ok - ${t.name} (${((Date.now() - started) / 1000).toFixed(1)} s)`);
    } catch (err) {
      failed++;
      console.log(`not ok - ${t.name}\n   ${String(err?.stack ?? err).split('\n').slice(0, 4).join('\n   ')}`);
    } finally {
      await context.close().catch(() => {});
    }
  }
} finally {
  await browser.close().catch(() => {});
  await server.close();
}
if (reportFile) await writeFile(reportFile, JSON.stringify(report, null, 2) + '\n');
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed === 0 ? 0 : 1);
