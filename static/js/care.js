// Residents and today's reminders on the dashboard: per resident, each occurrence due today (browser's day) with
// its state, loaded once at sign-in (and after every reconnect and at midnight), then kept current by the
// WebSocket topics "reminders" (every stored state change) and "residents" over the page's one socket
// (stream.js); a role the topics are not offered to polls every 10 s instead. Operators may confirm an open
// reminder for the resident. It starts when the dashboard signs in (body loses "logged-out") and stops when it
// signs out.

import { storedToken } from './session.js';
import { follow as followTopic } from './stream.js';

const $ = (id) => document.getElementById(id);
const REFRESH = 10000; // [ms] polling, only for a role without the topics
const KIND = { medication: 'Medication', appointment: 'Appointment', drink: 'Drink', custom: 'Reminder' };
const OPEN = new Set(['scheduled', 'delivering', 'shown', 'snoozed']);

async function call(method, path) {
  const res = await fetch(`/api/v1${path}`, {
    method, cache: 'no-store', headers: { Authorization: `Bearer ${storedToken()}` },
  });
  const body = await res.json().catch(() => ({}));
  if (!res.ok) throw new Error((body.error && body.error.message) || `${res.status}`);
  return body;
}

function hhmm(iso) {
  const d = new Date(iso);
  return d.toLocaleTimeString([], { hour: '2-digit', minute: '2-digit', hour12: false });
}

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

class CarePanel {
  constructor() {
    this.running = false;
    this.role = null;
    this.residents = [];
    this.occs = new Map(); // id -> occurrence due today
    this.pushed = null; // while a refresh is loading: id -> occurrence pushed meanwhile
    this.day = [0, 0]; // [ms] today's bounds in the browser's zone
    this.unfollow = [];
    this.poll = null;
    this.midnight = null;
    $('care-list').addEventListener('click', (ev) => this.onClick(ev));
  }

  async start() {
    if (this.running) return;
    this.running = true;
    try {
      this.role = (await call('GET', '/auth/whoami')).role;
    } catch {
      this.role = null;
    }
    if (!this.running) return;
    this.refresh();
    this.unfollow = [
      followTopic('reminders', (d) => this.onReminder(d), (ok) => this.live(ok)),
      followTopic('residents', (d) => this.onResident(d)),
    ];
  }

  stop() {
    this.running = false;
    for (const off of this.unfollow) off();
    this.unfollow = [];
    clearInterval(this.poll);
    clearTimeout(this.midnight);
    this.poll = null;
    this.occs.clear();
    this.residents = [];
    $('care-list').replaceChildren();
    $('resident-list').replaceChildren();
  }

  live(ok) {
    // (re)connected: reload what may have changed meanwhile; poll only if this role gets no pushes
    clearInterval(this.poll);
    this.poll = ok ? null : setInterval(() => this.refresh(), REFRESH);
    this.refresh();
  }

  async refresh() {
    const day0 = new Date();
    day0.setHours(0, 0, 0, 0);
    const day1 = new Date(day0);
    day1.setDate(day1.getDate() + 1);
    clearTimeout(this.midnight);
    this.midnight = setTimeout(() => this.refresh(), day1.getTime() - Date.now() + 1000);
    const q = `?from=${encodeURIComponent(day0.toISOString())}&to=${encodeURIComponent(day1.toISOString())}`;
    const pushed = new Map(); // what arrives while the lists load is newer than they are
    this.pushed = pushed;
    try {
      const [residents, occs] = await Promise.all([call('GET', '/residents'), call('GET', `/reminders/occurrences${q}`)]);
      if (!this.running) return;
      this.day = [day0.getTime(), day1.getTime()];
      this.residents = residents;
      this.occs = new Map(occs.map((o) => [o.id, o]));
      if (this.pushed === pushed) this.pushed = null;
      for (const o of pushed.values()) this.apply(o);
      this.show();
    } catch (err) {
      if (this.pushed === pushed) this.pushed = null;
      $('care-state').textContent = `Reminders unavailable: ${err.message}`;
    }
  }

  onReminder(data) {
    if (data.event !== 'state') return; // show / hide are for the tablet
    this.apply(data.occurrence);
  }

  apply(o) {
    if (this.pushed) this.pushed.set(o.id, o);
    const due = new Date(o.due).getTime();
    if (due < this.day[0] || due >= this.day[1]) return;
    this.occs.set(o.id, o);
    this.show();
  }

  onResident(data) {
    const others = this.residents.filter((r) => r.id !== (data.event === 'deleted' ? data.id : data.resident.id));
    this.residents = data.event === 'deleted' ? others : [...others, data.resident].sort((a, b) => (a.id < b.id ? -1 : 1));
    this.show();
  }

  show() {
    const occs = [...this.occs.values()].sort((a, b) => (a.due < b.due ? -1 : a.due > b.due ? 1 : a.id - b.id));
    this.render(this.residents, occs);
    $('care-state').textContent = this.residents.length ? '' : 'No residents yet.';
  }

  render(residents, occs) {
    const byResident = new Map(residents.map((r) => [r.id, []]));
    for (const o of occs) {
      if (!byResident.has(o.resident_id)) byResident.set(o.resident_id, []);
      byResident.get(o.resident_id).push(o);
    }
    const names = new Map(residents.map((r) => [r.id, r]));
    const groups = [];
    for (const [rid, list] of byResident) {
      const r = names.get(rid);
      const li = el('li', 'care-resident');
      li.dataset.resident = rid;
      li.append(el('h3', null, r ? `${r.name} · ${r.room}` : `${rid} (deleted)`));
      const ol = el('ol', 'care-occurrences');
      if (!list.length) ol.append(el('li', 'muted', 'Nothing due today.'));
      for (const o of list) ol.append(this.item(o));
      li.append(ol);
      groups.push(li);
    }
    $('care-list').replaceChildren(...groups);
    $('resident-list').replaceChildren(...residents.map((r) => {
      const tr = el('tr');
      for (const v of [r.name, r.room, r.person_id || '–', r.language]) tr.append(el('td', null, v));
      return tr;
    }));
  }

  item(o) {
    const li = el('li', `care-occ care-${o.state}`);
    li.dataset.id = String(o.id);
    li.append(el('span', 'care-time', hhmm(o.due)), el('span', 'care-kind', KIND[o.kind] || o.kind),
      el('span', 'care-title', o.title), el('span', `pill care-pill care-pill-${o.state}`, o.state));
    if (this.role === 'operator' && OPEN.has(o.state)) {
      const b = el('button', 'quiet', 'Confirm');
      b.type = 'button';
      b.dataset.confirm = String(o.id);
      b.setAttribute('aria-label', `Confirm ${o.title} at ${hhmm(o.due)}`);
      li.append(b);
    }
    return li;
  }

  async onClick(ev) {
    const id = ev.target && ev.target.dataset ? ev.target.dataset.confirm : null;
    if (!id) return;
    ev.target.disabled = true;
    try {
      this.apply(await call('POST', `/reminders/occurrences/${encodeURIComponent(id)}/confirm`));
    } catch (err) {
      ev.target.disabled = false;
      $('care-state').textContent = `Could not confirm: ${err.message}`;
    }
  }
}

const panel = new CarePanel();
const follow = () => (document.body.classList.contains('logged-out') ? panel.stop() : panel.start());
new MutationObserver(follow).observe(document.body, { attributes: true, attributeFilter: ['class'] });
follow();
