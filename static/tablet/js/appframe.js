// An app's page in the kiosk: a sandboxed iframe (scripts only: an opaque origin, no same-origin access, no top
// navigation, no pop-ups, no forms) and the bridge. The page posts JSON-RPC 2.0 messages to the kiosk
// (window.parent.postMessage); the kiosk sends them on a stream of its own opened as that app (a ticket from
// POST /tablet/apps/{id}/ticket), so each call has exactly the app's scopes, and posts the answers and event
// notifications back. The page never sees a token or a ticket; the kiosk's bar (Help) stays outside the frame and
// the emergency dialogue replaces the whole screen.

import { Stream } from './api.js';
import { el } from './ui.js';

const MAX_MESSAGE = 65536; // [characters] as the server's own limit for one stream message

function isRpc(msg) {
  const one = (m) => m && typeof m === 'object' && !Array.isArray(m) && m.jsonrpc === '2.0';
  return Array.isArray(msg) ? msg.length > 0 && msg.every(one) : one(msg);
}

export class AppFrame {
  constructor(app, language) {
    this.app = app;
    this.frame = el('iframe', {
      class: 'app-frame', id: 'app-frame', title: app.title[language] || app.name,
      sandbox: 'allow-scripts', referrerpolicy: 'no-referrer', allow: '', 'data-app': app.id,
    });
    this.language = language;
    this.queue = []; // messages from the page before the stream is open
    this.up = false;
    this.stream = new Stream([], (msg) => this.fromRobot(msg), (up) => this.linked(up),
      `/tablet/apps/${encodeURIComponent(app.id)}/ticket`);
    this.onPage = (ev) => this.fromPage(ev);
    window.addEventListener('message', this.onPage);
    this.frame.addEventListener('load', () => this.post({ type: 'mobika.hello', language: this.language }));
    this.frame.src = app.url;
    this.node = el('section', { class: 'app-screen', 'data-screen': 'app', 'aria-label': this.frame.title },
      this.frame);
    this.stream.open();
  }

  post(msg) {
    if (this.frame.contentWindow) this.frame.contentWindow.postMessage(msg, '*'); // an opaque origin: only '*'
  }

  linked(up) {
    this.up = up;
    if (!up) return;
    for (const m of this.queue.splice(0)) this.stream.send(m);
  }

  fromPage(ev) {
    if (ev.source !== this.frame.contentWindow) return; // only this app's own frame speaks for it
    const msg = ev.data;
    if (typeof msg === 'string' || JSON.stringify(msg ?? null).length > MAX_MESSAGE) return;
    if (!isRpc(msg)) return;
    if (this.up) this.stream.send(msg);
    else if (this.queue.length < 32) this.queue.push(msg);
  }

  fromRobot(msg) {
    if (isRpc(msg)) this.post(msg); // answers and notifications; the stream's own messages stay in the kiosk
  }

  close() {
    window.removeEventListener('message', this.onPage);
    this.stream.close();
    this.frame.src = 'about:blank';
  }
}
