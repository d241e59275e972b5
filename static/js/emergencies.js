// Emergencies on the dashboard: open ones (and the last closed ones) with their state, the dialogue on the
// tablet and the timeline of what happened; operators mark "Staff on site" (the robot returns) and "Resolve".
// Refreshed every 2 s and after each click. Self-contained like alerts.js: runs while the dashboard is signed in.
// The staff alert and what was added to it show the words staff read, in the dashboard's language (the entry's
// ``texts``); the engineers' line is the entry's tooltip.

import { api, request } from './api.js';
import { lang } from './formkit.js';

const $ = (id) => document.getElementById(id);
const REFRESH = 2000; // [ms]
const CLOSED = new Set(['resolved', 'nobody_found', 'canceled']);
const SHOW_CLOSED = 5;
const KIND = { fall: 'Fall', help: 'Call for help', sensor: 'Sensor alarm' };
const QUESTION = { need_help: 'Do you need help?', confirm_no: 'Are you sure you do not need help?' };
const EVENT = {
  reported: 'reported', merged: 'second report merged', dispatched: 'robot dispatched', not_dispatched: 'robot not sent',
  searching: 'searching', arrived: 'robot beside the person', tablet: 'tablet lowered', asked: 'asked',
  answered: 'answered', timed_out: 'no answer', alert: 'staff alerted', alert_note: 'added to the alert',
  alert_failed: 'alert failed',
  staff_on_site: 'staff on site', returning: 'robot returning', returned: 'robot back', resolved: 'resolved',
  nobody_found: 'nobody found', preempted: 'task preempted, sent again', task_ended: 'robot task ended',
  robot_cannot_respond: 'robot cannot respond', restart: 'server restarted', tablet_failed: 'tablet did not move',
};

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

function clock(t) {
  return new Date(t * 1000).toLocaleTimeString([], { hour: '2-digit', minute: '2-digit', second: '2-digit', hour12: false });
}

function where(e) {
  if (!e.place) return 'unknown place';
  if (e.place.location) return e.place.location;
  return `(${e.place.x.toFixed(1)}, ${e.place.y.toFixed(1)}) m`;
}

/** An entry's words in the page's language ({lang: text} or {lang: {title, body}}), or null when it has none. */
export function wordsOf(texts) {
  const w = texts && (texts[lang()] || texts.en);
  if (!w) return null;
  return typeof w === 'string' ? w : [w.title, w.body].filter(Boolean).join(': ');
}

function detail(entry) {
  const d = entry.detail || {};
  const words = wordsOf(d.texts);
  if (words) return words;
  if (entry.event === 'asked') return QUESTION[d.question] || d.question;
  if (entry.event === 'answered') return `${d.answer} (${d.by})`;
  if (entry.event === 'searching') return d.place;
  if (entry.event === 'alert') return `${d.severity}: ${d.message}`;
  if (entry.event === 'merged' || entry.event === 'reported') return d.source;
  if (entry.event === 'staff_on_site' || entry.event === 'resolved') return d.by;
  if (entry.event === 'tablet') return `${d.preset}, ${d.height} m`;
  if (entry.event === 'nobody_found') return `searched ${(d.searched || []).join(', ')}`;
  if (entry.event === 'task_ended' || entry.event === 'robot_cannot_respond') return d.reason || d.why || d.state;
  return '';
}

class EmergencyPanel {
  constructor() {
    this.timer = null;
    this.role = null;
    $('emergency-list').addEventListener('click', (ev) => this.onClick(ev));
  }

  async start() {
    if (this.timer) return;
    try {
      this.role = (await api.whoami()).role;
    } catch {
      this.role = null;
    }
    this.refresh();
    this.timer = setInterval(() => this.refresh(), REFRESH);
  }

  stop() {
    clearInterval(this.timer);
    this.timer = null;
    $('emergency-list').replaceChildren();
  }

  async refresh() {
    try {
      const all = await request('GET', '/emergencies');
      const open = all.filter((e) => !CLOSED.has(e.state));
      const closed = all.filter((e) => CLOSED.has(e.state)).slice(0, SHOW_CLOSED);
      $('emergency-list').replaceChildren(...open.map((e) => this.item(e)), ...closed.map((e) => this.item(e)));
      $('emergencies-count').textContent = String(open.length);
      $('emergencies-count').className = `pill ${open.length ? 'pill-off' : 'pill-ok'}`;
      $('emergencies-state').textContent = all.length ? '' : 'No emergencies.';
    } catch (err) {
      $('emergencies-state').textContent = `Emergencies unavailable: ${err.message}`;
    }
  }

  item(e) {
    const li = el('li', `emergency emergency-${e.state}${CLOSED.has(e.state) ? ' emergency-closed' : ''}`);
    li.dataset.id = e.id;
    const head = el('div', 'emergency-head');
    head.append(el('strong', null, KIND[e.kind] || e.kind), el('span', 'emergency-where', `${where(e)}${e.resident_id ? ` · ${e.resident_id}` : ''}`),
      el('span', `pill emergency-pill emergency-pill-${e.state}`, e.state.replace('_', ' ')));
    li.append(head);
    const d = e.dialogue;
    if (d && (d.state === 'asking' || d.state === 'confirming')) {
      li.append(el('p', 'emergency-dialogue', `Tablet asks: ${QUESTION[d.question]} (${Math.round(d.seconds_left)} s left)`));
    }
    const ol = el('ol', 'emergency-timeline');
    for (const entry of e.timeline) {
      const row = el('li', `emergency-event emergency-event-${entry.event}`);
      const what = el('span', 'emergency-d', detail(entry));
      const technical = entry.detail && entry.detail.texts && (entry.detail.message || entry.detail.text);
      if (technical) what.title = technical; // the engineers' line
      row.append(el('span', 'emergency-t', clock(entry.t)), el('span', 'emergency-e', EVENT[entry.event] || entry.event),
        what);
      ol.append(row);
    }
    li.append(ol);
    if (this.role === 'operator' && !CLOSED.has(e.state)) {
      const actions = el('div', 'emergency-actions');
      if (e.state !== 'staff_on_site') actions.append(this.button('on_site', 'Staff on site', e));
      actions.append(this.button('resolve', 'Resolve', e));
      li.append(actions);
    }
    return li;
  }

  button(action, label, e) {
    const b = el('button', action === 'resolve' ? 'quiet' : '', label);
    b.type = 'button';
    b.dataset.action = action;
    b.dataset.id = e.id;
    b.setAttribute('aria-label', `${label}: ${KIND[e.kind] || e.kind} at ${where(e)}`);
    return b;
  }

  async onClick(ev) {
    const { action, id } = (ev.target && ev.target.dataset) || {};
    if (!action || !id) return;
    ev.target.disabled = true;
    try {
      await request('POST', `/emergencies/${encodeURIComponent(id)}/${action}`);
    } catch (err) {
      $('emergencies-state').textContent = `Could not ${action.replace('_', ' ')}: ${err.message}`;
    }
    this.refresh();
  }
}

const panel = new EmergencyPanel();
const follow = () => (document.body.classList.contains('logged-out') ? panel.stop() : panel.start());
new MutationObserver(follow).observe(document.body, { attributes: true, attributeFilter: ['class'] });
follow();
