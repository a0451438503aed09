// The analysis worker: loads the `lise-worker` wasm module (Trunk builds it
// beside this file, unhashed: see index.html), whose `main` installs the
// message handler. Messages that arrive while it loads are kept and handed
// over once it runs.
import init from './lise-worker.js';

const queued = [];
self.onmessage = (event) => queued.push(event);

let started = false;
try {
  const wasm = await init({ module_or_path: new URL('lise-worker_bg.wasm', import.meta.url) });
  // The module's memory, which only grows: its size is the worker's peak
  // (the e2e tests report it after a tuning).
  self.liseMemory = wasm.memory;
  started = true;
} catch (err) {
  // An uncaught error becomes an `error` event on the page's Worker object,
  // which reports it with whatever the page had asked for.
  setTimeout(() => { throw err; });
}

if (started) {
  self.postMessage({ kind: 'ready' });
  for (const event of queued) self.onmessage(event);
}
