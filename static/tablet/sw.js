// The kiosk's service worker: keeps the app shell (page, scripts, styles, strings) so that a reload while the
// robot is down shows the kiosk and its "no connection" state instead of the browser's error page. Network first
// (a new version is picked up at once), the cache when the robot does not answer; the API is never cached.

const CACHE = 'mobika-kiosk-v3';
const SHELL = [
  './', 'index.html', 'tablet.css', 'manifest.webmanifest', 'icon.svg',
  'js/api.js', 'js/appframe.js', 'js/calls.js', 'js/device.js', 'js/games.js', 'js/kiosk.js', 'js/screens.js',
  'js/services.js',
  'js/ui.js',
  'i18n/de.js', 'i18n/en.js', '/call/js/rtc.js',
];

self.addEventListener('install', (event) => {
  event.waitUntil(caches.open(CACHE).then((cache) => cache.addAll(SHELL)).then(() => self.skipWaiting()));
});

self.addEventListener('activate', (event) => {
  event.waitUntil(caches.keys()
    .then((keys) => Promise.all(keys.filter((k) => k !== CACHE).map((k) => caches.delete(k))))
    .then(() => self.clients.claim()));
});

async function shell(request) {
  const cache = await caches.open(CACHE);
  try {
    const response = await fetch(request, { cache: 'no-store' });
    if (response.ok) await cache.put(request, response.clone());
    return response;
  } catch (err) {
    const hit = await cache.match(request, { ignoreSearch: true })
      || (request.mode === 'navigate' ? await cache.match('./') : undefined);
    if (hit) return hit;
    throw err;
  }
}

self.addEventListener('fetch', (event) => {
  const url = new URL(event.request.url);
  const scope = new URL(self.registration.scope);
  if (event.request.method !== 'GET' || url.origin !== scope.origin || !url.pathname.startsWith(scope.pathname)) return;
  event.respondWith(shell(event.request));
});
