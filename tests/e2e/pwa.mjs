// End-to-end tests of the app as an offline PWA: manifest, service worker
// (offline after one visit, the update banner) and the Content-Security-Policy.
// tests/e2e/run.mjs registers them with its harness:
//
//   import { pwaTests } from './pwa.mjs';
//   pwaTests(test, { openApp, upload, fixture, assert, settled, saved, textureEstimate });
//
// Each test gets a fresh browser context, so no service worker is left over
// from another test.
import { overrides } from './server.mjs';

/** Waits until a service worker controls the page; returns its script URL. */
async function controlled(page) {
  await page.waitForFunction(() => navigator.serviceWorker.controller !== null, null, { timeout: 60_000 });
  return page.evaluate(() => navigator.serviceWorker.controller.scriptURL);
}

const cacheNames = (page) => page.evaluate(() => caches.keys());

/** Fetches `path` from inside the page (through its service worker). */
const pageFetch = (page, path) => page.evaluate(async (p) => {
  const r = await fetch(p);
  return { status: r.status, type: r.headers.get('content-type'), bytes: (await r.arrayBuffer()).byteLength };
}, path);

export function pwaTests(test, { openApp, upload, fixture, assert, settled, saved, textureEstimate }) {
  test('the web manifest is linked and valid: name, start_url, scope, fetchable icons (192, 512, maskable)', async ({ context, url }) => {
    const { page, errors } = await openApp(context, url);
    const href = await page.locator('link[rel="manifest"]').getAttribute('href');
    assert(href, 'a <link rel="manifest">');
    const manifestUrl = new URL(href, page.url()).href;
    const res = await page.evaluate(async (u) => {
      const r = await fetch(u);
      return { status: r.status, type: r.headers.get('content-type'), text: await r.text() };
    }, manifestUrl);
    assert(res.status === 200, `manifest status ${res.status}`);
    const m = JSON.parse(res.text);
    assert(m.name === 'LISE' && m.short_name, `name "${m.name}", short_name "${m.short_name}"`);
    assert(m.display === 'standalone', `display ${m.display}`);
    assert(new URL(m.start_url, manifestUrl).href === url, `start_url ${m.start_url} is the app (${url})`);
    assert(new URL(m.start_url, manifestUrl).href.startsWith(new URL(m.scope, manifestUrl).href), 'start_url within scope');
    const theme = await page.locator('meta[name="theme-color"]').getAttribute('content');
    assert(m.theme_color === theme, `theme_color ${m.theme_color}, page ${theme}`);
    assert(/^#[0-9a-f]{6}$/i.test(m.background_color ?? ''), `background_color ${m.background_color}`);
    // Chromium's own reading of it: no parse errors, the same name.
    const cdp = await context.newCDPSession(page);
    const parsed = await cdp.send('Page.getAppManifest');
    assert(parsed.url === manifestUrl, `Chromium found the manifest at ${parsed.url}`);
    assert(parsed.errors.length === 0, `manifest errors: ${JSON.stringify(parsed.errors)}`);
    // Every icon (and the apple-touch-icon) is a PNG of the size it claims.
    const icons = [...m.icons];
    const apple = await page.locator('link[rel="apple-touch-icon"]').getAttribute('href');
    assert(apple, 'an apple-touch-icon');
    icons.push({ src: new URL(apple, page.url()).href, sizes: '180x180', type: 'image/png' });
    for (const icon of icons) {
      const src = new URL(icon.src, manifestUrl).href;
      const got = await page.evaluate(async (u) => {
        const r = await fetch(u);
        if (!r.ok) return { status: r.status };
        const bitmap = await createImageBitmap(await r.blob());
        return { status: r.status, type: r.headers.get('content-type'), size: `${bitmap.width}x${bitmap.height}` };
      }, src);
      assert(got.status === 200 && got.type === 'image/png', `${src}: ${JSON.stringify(got)}`);
      assert(got.size === icon.sizes, `${src} is ${got.size}, manifest says ${icon.sizes}`);
    }
    const any = (s) => m.icons.some((i) => i.sizes === s && (i.purpose ?? 'any').split(' ').includes('any'));
    assert(any('192x192') && any('512x512'), 'icons of 192 and 512 px');
    assert(m.icons.some((i) => (i.purpose ?? '').split(' ').includes('maskable')), 'a maskable icon');
    assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
    await page.close();
  });

  test('after one visit the app works offline: it renders, measures a photo in the worker, estimates from the texture, and keeps the inspection', async ({ context, url }) => {
    // The CPU backend: the estimate's model and code come from the cache
    // either way, and the CPU is the quick one here.
    const { page, errors } = await openApp(context, `${url}?backend=cpu`);
    const script = await controlled(page);
    assert(script === new URL('sw.js', url).href, `controlled by ${script}`);
    assert((await page.getByTestId('update-banner').count()) === 0, 'a first install is no update');
    // The bundled model's size, from the server, not through the browser.
    const modelBytes = (await (await fetch(new URL('models/demo.lise', url))).arrayBuffer()).byteLength;
    await context.setOffline(true);
    try {
      await page.reload();
      await page.getByTestId('photo-input').waitFor({ state: 'attached', timeout: 60_000 });
      const { bytes } = await fixture('marker');
      await upload(page, 'offline.jpg', 'image/jpeg', bytes);
      await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
      await settled(page);
      const text = await page.getByTestId('scale-value').textContent();
      assert(Number.isFinite(parseFloat(text)), `scale-value "${text}"`);
      // The worker (worker.js and the lise-worker module) came from the cache too.
      const ranIn = await page.getByTestId('analysis-info').getAttribute('data-ran-in');
      assert(ranIn === 'worker', `analysis ran in "${ranIn}" offline`);
      const model = await pageFetch(page, 'models/demo.lise');
      assert(model.status === 200 && model.bytes === modelBytes, `model offline: ${JSON.stringify(model)}, want ${modelBytes} bytes`);
      const estimate = await textureEstimate(page, 120_000);
      assert(Number.isFinite(estimate.value) && estimate.value > 0, `a texture estimate offline: ${JSON.stringify(estimate)}`);
      assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
      // The control: the network really is off (a file not in the cache fails).
      const reached = await page.evaluate(() => fetch('not-in-the-build.txt').then(() => true, () => false));
      assert(!reached, 'a file outside the cache was fetched: the page is not offline');
      // The inspection is kept on the device: another offline reload brings it back.
      await saved(page, 0);
      await page.reload();
      await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
      const item = await page.getByTestId('inspection-item').first().textContent();
      assert(/offline/.test(item), `the kept inspection after an offline reload: ${item}`);
    } finally {
      await context.setOffline(false);
    }
    await page.close();
  });

  test('no Content-Security-Policy violation while loading and measuring a photo (and the policy is enforced)', async ({ context, url }) => {
    const reported = [];
    context.on('console', (m) => { if (/Content[- ]Security[- ]Policy/i.test(m.text())) reported.push(m.text()); });
    await context.addInitScript(() => {
      window.__csp = [];
      document.addEventListener('securitypolicyviolation', (e) => window.__csp.push(`${e.effectiveDirective} ${e.blockedURI}`));
    });
    const { page, errors } = await openApp(context, url);
    const policy = await page.locator('meta[http-equiv="Content-Security-Policy"]').getAttribute('content');
    for (const d of ["default-src 'self'", "script-src 'self' 'wasm-unsafe-eval'", "style-src 'self'", "object-src 'none'"]) {
      assert(policy?.includes(d), `the policy has ${d}: "${policy}"`);
    }
    assert(!/unsafe-inline/.test(policy), `no 'unsafe-inline': "${policy}"`);
    await controlled(page);
    const { bytes } = await fixture('marker');
    await upload(page, 'survey-photo.jpg', 'image/jpeg', bytes);
    await page.getByTestId('scale-value').waitFor({ timeout: 60_000 });
    await settled(page);
    await page.waitForTimeout(300);
    const violations = await page.evaluate(() => window.__csp);
    assert(violations.length === 0, `violations: ${violations.join(' | ')}`);
    assert(reported.length === 0, `console: ${reported.join(' | ')}`);
    assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
    // The control: an inline script is refused, and the listener hears of it.
    await page.evaluate(() => {
      const s = document.createElement('script');
      s.textContent = 'window.__inlineRan = true;';
      document.head.append(s);
    });
    await page.waitForFunction(() => window.__csp.length > 0, null, { timeout: 5_000 });
    assert(!(await page.evaluate(() => window.__inlineRan)), 'an inline script ran: the policy is not enforced');
    await page.close();
  });

  test('a new build is offered with a banner; Reload switches to it and drops the old cache', async ({ context, url }) => {
    const { page, errors } = await openApp(context, url);
    await controlled(page);
    const before = await cacheNames(page);
    assert(before.length === 1 && before[0].startsWith('lise-'), `caches ${before}`);
    try {
      // A rebuild gives sw.js a new VERSION (and file list): serve that.
      overrides.set('/sw.js', (body) => {
        const text = body.toString('utf8');
        const next = text.replace(/^const VERSION = "([^"]+)";$/m, 'const VERSION = "$1-next";');
        if (next === text) throw new Error('sw.js has no VERSION line');
        return next;
      });
      await page.reload();
      const banner = page.getByTestId('update-banner');
      await banner.waitFor({ timeout: 60_000 });
      assert((await banner.getAttribute('role')) === 'status', 'the banner is a status region');
      assert((await banner.textContent()).includes('A new version of LISE is ready'), `banner "${await banner.textContent()}"`);
      // Still the old version until the user says so, and offered again on
      // the next visit (the new worker waits).
      assert((await cacheNames(page)).includes(before[0]), 'old cache kept while the new worker waits');
      await page.reload();
      await page.getByTestId('photo-input').waitFor({ state: 'attached', timeout: 60_000 });
      await banner.waitFor({ timeout: 30_000 });
      const loaded = page.waitForEvent('load', { timeout: 60_000 });
      await banner.getByRole('button', { name: 'Reload' }).click();
      await loaded;
      await page.getByTestId('photo-input').waitFor({ state: 'attached', timeout: 60_000 });
      await controlled(page);
      const after = await cacheNames(page);
      assert(after.length === 1 && after[0] === `${before[0]}-next`, `caches after the update: ${after}`);
      assert((await page.getByTestId('update-banner').count()) === 0, 'no banner after the update');
    } finally {
      overrides.delete('/sw.js');
    }
    assert(errors.length === 0, `page errors: ${errors.join(' | ')}`);
    await page.close();
  });
}
