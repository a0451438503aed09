// The analysis worker. It runs the app's own wasm module (the page passes the
// URLs of its wasm-bindgen module and wasm binary as ?glue=...&wasm=...): the
// module's `main` sees that it is inside a worker and installs the message
// handler in place of the app.
const queued = [];
self.onmessage = (event) => queued.push(event);

let started = false;
try {
  const params = new URL(self.location.href).searchParams;
  const glue = params.get('glue');
  if (!glue) throw new Error('no module URL given');
  const bindings = await import(glue);
  await bindings.default({ module_or_path: params.get('wasm') });
  started = true;
} catch (err) {
  // An uncaught error becomes an `error` event on the page's Worker object;
  // the page then does the work itself.
  setTimeout(() => { throw err; });
}

if (started) {
  self.postMessage({ kind: 'ready' });
  for (const event of queued) self.onmessage(event);
}
