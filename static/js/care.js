// Residents and today's reminders on the dashboard: per resident, each occurrence due today (browser's day) with
// its state, refreshed every 10 s; operators may confirm an open one for the resident. Self-contained like
// alerts.js: it starts when the dashboard signs in (body loses "logged-out") and stops when it signs out.

import { storedToken } from './session.js';

const $ = (id) => document.getElementById(id);
const REFRESH = 10000; // [ms]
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
    this.timer = null;
    this.role = null;
    $('care-list').addEventListener('click', (ev) => this.onClick(ev));
  }

  async start() {
    if (this.timer) return;
    try {
      this.role = (await call('GET', '/auth/whoami')).role;
    } catch {
      this.role = null;
    }
    this.refresh();
    this.timer = setInterval(() => this.refresh(), REFRESH);
  }

  stop() {
    clearInterval(this.timer);
    this.timer = null;
    $('care-list').replaceChildren();
    $('resident-list').replaceChildren();
  }

  async refresh() {
    const day0 = new Date();
    day0.setHours(0, 0, 0, 0);
    const day1 = new Date(day0.getTime() + 86400000);
    const q = `?from=${encodeURIComponent(day0.toISOString())}&to=${encodeURIComponent(day1.toISOString())}`;
    try {
      const [residents, occs] = await Promise.all([call('GET', '/residents'), call('GET', `/reminders/occurrences${q}`)]);
      this.render(residents, occs);
      $('care-state').textContent = residents.length ? '' : 'No residents yet.';
    } catch (err) {
      $('care-state').textContent = `Reminders unavailable: ${err.message}`;
    }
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
      await call('POST', `/reminders/occurrences/${encodeURIComponent(id)}/confirm`);
    } catch (err) {
      $('care-state').textContent = `Could not confirm: ${err.message}`;
    }
    this.refresh();
  }
}

const panel = new CarePanel();
const follow = () => (document.body.classList.contains('logged-out') ? panel.stop() : panel.start());
new MutationObserver(follow).observe(document.body, { attributes: true, attributeFilter: ['class'] });
follow();
