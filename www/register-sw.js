// Registers the service worker (sw.js) and offers a new version when one has
// been installed: a banner with a Reload button, which tells the waiting
// worker to take over and reloads the page once it has. A file of its own,
// not inline, because the Content-Security-Policy forbids inline scripts;
// plain DOM, because it must work whatever the Yew app (in #app) is doing.

// Only a takeover the user asked for reloads the page: the first install also
// changes the controller (clients.claim), and must not reload under the user.
let reloadOnChange = false;

function showUpdateBanner(waiting) {
  if (document.querySelector('[data-testid="update-banner"]')) return;
  const banner = document.createElement('div');
  banner.className = 'update-banner';
  banner.dataset.testid = 'update-banner';
  // A status region: screen readers announce it without moving the focus.
  banner.setAttribute('role', 'status');
  const text = document.createElement('span');
  text.textContent = 'A new version of LISE is ready';
  const button = document.createElement('button');
  button.type = 'button';
  button.className = 'button';
  button.textContent = 'Reload';
  button.addEventListener('click', () => {
    button.disabled = true;
    reloadOnChange = true;
    waiting.postMessage({ type: 'SKIP_WAITING' });
  });
  banner.append(text, button);
  document.body.append(banner);
}

if ('serviceWorker' in navigator) {
  navigator.serviceWorker.addEventListener('controllerchange', () => {
    if (reloadOnChange) window.location.reload();
  });
  try {
    const registration = await navigator.serviceWorker.register('sw.js');
    // Offer a worker once it is installed, if another one runs this page
    // (with no controller it is the first install, not an update).
    const offer = (worker) => {
      if (worker?.state === 'installed' && navigator.serviceWorker.controller) showUpdateBanner(worker);
    };
    const watch = (worker) => worker?.addEventListener('statechange', () => offer(worker));
    // One may have been installed on an earlier visit and wait; or be
    // installing already (the browser checks for a new sw.js on navigation).
    offer(registration.waiting);
    watch(registration.installing);
    registration.addEventListener('updatefound', () => watch(registration.installing));
  } catch (err) {
    // The app works without it, only not offline: say so quietly.
    console.warn('lise: no offline support, the service worker did not register:', err);
  }
}
