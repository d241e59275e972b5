// The dashboard's tablet card (operators): "Pair a tablet" shows a six-digit code and its QR code (drawn by the
// server), the paired tablets with a Revoke button, and the activation log of the kiosk's games per resident.
// Self-contained like care.js: it starts when the dashboard signs in and stops when it signs out. The tablets and
// the log are polled (a tablet's presence has no topic); the residents' names come over the WebSocket topic
// "residents", loaded after every (re)connect, so the poll fetches no /residents.

import { storedToken } from './session.js';
import { follow as followTopic } from './stream.js';

const $ = (id) => document.getElementById(id);
const REFRESH = 15000; // [ms]
const ACTIVITY = { memory: 'Memory game', quiz: 'Quiz' };

async function call(method, path, body) {
  const headers = { Authorization: `Bearer ${storedToken()}` };
  const init = { method, cache: 'no-store', headers };
  if (body !== undefined) {
    headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(body);
  }
  const res = await fetch(`/api/v1${path}`, init);
  if (res.status === 204) return null;
  const data = await res.json().catch(() => ({}));
  if (!res.ok) throw new Error((data.error && data.error.message) || `${res.status}`);
  return data;
}

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

function when(iso) {
  return new Date(iso).toLocaleString([], { day: '2-digit', month: '2-digit', hour: '2-digit', minute: '2-digit', hour12: false });
}

class TabletPanel {
  constructor() {
    this.running = false;
    this.timer = null;
    this.unfollow = null;
    this.names = new Map(); // resident id -> name
    this.shown = null; // the last [tablets, log], drawn again when a name changes
    this.expiry = null;
    $('pair-button').addEventListener('click', () => this.pair());
    $('tablet-list').addEventListener('click', (ev) => this.onRevoke(ev));
  }

  async start() {
    if (this.running) return; // every class change of the body calls this, also while whoami is on its way
    this.running = true;
    let role = null;
    try {
      role = (await call('GET', '/auth/whoami')).role;
    } catch {
      role = null;
    }
    if (!this.running) return;
    $('tablet-card').hidden = role !== 'operator';
    if (role !== 'operator') return;
    this.unfollow = followTopic('residents', (d) => this.onResident(d), () => this.loadNames());
    this.refresh();
    this.timer = setInterval(() => this.refresh(), REFRESH);
  }

  stop() {
    this.running = false;
    if (this.unfollow) this.unfollow();
    this.unfollow = null;
    clearInterval(this.timer);
    clearInterval(this.expiry);
    this.timer = null;
    this.names = new Map();
    this.shown = null;
    $('pair-box').hidden = true;
    $('tablet-list').replaceChildren();
    $('activity-list').replaceChildren();
  }

  async pair() {
    const label = $('pair-label').value.trim() || 'tablet';
    try {
      const code = await call('POST', '/pairing/codes', { label });
      $('pair-qr').src = code.qr_svg;
      $('pair-code').textContent = `${code.code.slice(0, 3)} ${code.code.slice(3)}`;
      $('pair-code').dataset.code = code.code;
      $('pair-url').textContent = code.url;
      $('pair-box').hidden = false;
      const until = Date.now() + code.expires_in * 1000;
      clearInterval(this.expiry);
      const tick = () => {
        const left = Math.max(0, Math.round((until - Date.now()) / 1000));
        $('pair-expiry').textContent = left > 0
          ? `Valid for ${Math.floor(left / 60)}:${String(left % 60).padStart(2, '0')} min, once.`
          : 'Expired: make a new code.';
        if (left === 0) clearInterval(this.expiry);
      };
      tick();
      this.expiry = setInterval(tick, 1000);
      $('tablet-state').textContent = '';
    } catch (err) {
      $('tablet-state').textContent = `Could not make a pairing code: ${err.message}`;
    }
  }

  async loadNames() {
    try {
      const residents = await call('GET', '/residents');
      if (!this.running) return;
      this.names = new Map(residents.map((r) => [r.id, r.name]));
      if (this.shown) this.render(...this.shown);
    } catch {
      // signed out meanwhile: start() loads them again
    }
  }

  onResident(data) {
    if (data.event === 'deleted') this.names.delete(data.id);
    else this.names.set(data.resident.id, data.resident.name);
    if (this.shown) this.render(...this.shown);
  }

  async refresh() {
    try {
      const [tablets, log] = await Promise.all([call('GET', '/pairing/tablets'), call('GET', '/tablet/activities')]);
      if (this.running) this.render(tablets, log);
    } catch (err) {
      $('tablet-state').textContent = `Tablets unavailable: ${err.message}`;
    }
  }

  render(tablets, log) {
    this.shown = [tablets, log];
    const names = this.names;
    $('tablet-list').replaceChildren(...tablets.map((tab) => {
      const li = el('li', 'tablet-item');
      const presence = el('span', `tablet-presence ${tab.online ? 'tablet-online' : 'tablet-offline'}`,
        tab.online ? 'online' : 'offline');
      presence.dataset.online = tab.online ? 'yes' : 'no';
      const seen = tab.last_seen ? `last seen ${when(tab.last_seen)}` : 'never seen since the robot started';
      li.append(presence, el('span', 'tablet-text', `${tab.label} · ${seen} · paired ${when(tab.created)}`));
      const b = el('button', 'quiet', 'Revoke');
      b.type = 'button';
      b.dataset.revoke = tab.id;
      b.setAttribute('aria-label', `Revoke ${tab.label}`);
      li.append(b);
      return li;
    }));
    $('tablets-empty').hidden = tablets.length > 0;
    $('activity-list').replaceChildren(...log.slice(0, 20).map((a) => {
      const tr = el('tr');
      tr.dataset.id = String(a.id);
      const who = a.resident_id ? (names.get(a.resident_id) || a.resident_id) : '–';
      const mins = Math.max(1, Math.round(a.duration / 60));
      for (const v of [when(a.created), who, ACTIVITY[a.activity] || a.activity, `${a.score} / ${a.max_score}`, `${mins} min`]) {
        tr.append(el('td', null, v));
      }
      return tr;
    }));
    $('activity-empty').hidden = log.length > 0;
  }

  async onRevoke(ev) {
    const id = ev.target && ev.target.dataset ? ev.target.dataset.revoke : null;
    if (!id) return;
    ev.target.disabled = true;
    try {
      await call('DELETE', `/pairing/tablets/${encodeURIComponent(id)}`);
    } catch (err) {
      $('tablet-state').textContent = `Could not revoke: ${err.message}`;
    }
    this.refresh();
  }
}

const panel = new TabletPanel();
const follow = () => (document.body.classList.contains('logged-out') ? panel.stop() : panel.start());
new MutationObserver(follow).observe(document.body, { attributes: true, attributeFilter: ['class'] });
follow();
