// LISE's service worker: the whole app works offline after the first visit.
//
// Every file of the build is cached on install, under a cache named after a
// hash of their contents, and served from that cache first. A new build makes
// a new sw.js (its VERSION and FILES differ), which the browser installs
// beside the running one; it waits until the page asks it to take over
// (register-sw.js shows a "new version" banner), then drops the old caches.
//
// The two lines below are written after each build by www/precache.mjs (a
// Trunk post_build hook), which lists the staged dist folder. Paths are
// relative to this file, so the app also works under a sub-path.
const VERSION = 'unbuilt';
const FILES = [];

const PREFIX = 'lise-';
const CACHE = PREFIX + VERSION;

self.addEventListener('install', (event) => {
  event.waitUntil((async () => {
    const cache = await caches.open(CACHE);
    // cache: 'reload' skips the HTTP cache, so a stale copy of an unhashed
    // file (index.html, worker.js) never lands in the new version's cache.
    await cache.addAll(FILES.map((f) => new Request(f, { cache: 'reload' })));
  })());
  // No skipWaiting() here: swapping the code under a running page could mix
  // an old page with new wasm. The first install has no page to disturb and
  // activates at once anyway.
});

self.addEventListener('activate', (event) => {
  event.waitUntil((async () => {
    for (const key of await caches.keys()) {
      if (key.startsWith(PREFIX) && key !== CACHE) await caches.delete(key);
    }
    // Control the page that installed us without waiting for a reload, so
    // a first visit is enough to work offline.
    await self.clients.claim();
  })());
});

self.addEventListener('message', (event) => {
  if (event.data?.type === 'SKIP_WAITING') self.skipWaiting();
});

self.addEventListener('fetch', (event) => {
  const request = event.request;
  if (request.method !== 'GET' || new URL(request.url).origin !== self.location.origin) return;
  event.respondWith((async () => {
    const cache = await caches.open(CACHE);
    // ignoreSearch: every file here is static, so a query (the page's
    // ?backend=…) never picks the content.
    const hit = await cache.match(request, { ignoreSearch: true });
    if (hit) return hit;
    // A single-page app: any page in scope is index.html (also "./" itself).
    if (request.mode === 'navigate') {
      const index = await cache.match('index.html');
      if (index) return index;
    }
    return fetch(request);
  })());
});
