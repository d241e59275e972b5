// The ward view for care staff: sign in (staff account or token), then what needs attention first (alerts and
// emergencies, each with the resident, the room large, the place by name, the local time and one-click buttons),
// today's reminders per resident, today's plan, the tablets and the robot; a beep per severity, a banner when sound is
// blocked; for nurses (operators) the Guest links card of the dashboard (make, show with its QR code, revoke).
// Polls the API (fast: alerts, emergencies, status; slow: residents, places, reminders, tablets, the plan).

import { setToken } from '/dashboard/js/api.js';
import { Beeper } from '/dashboard/js/beeper.js';
import { mountGuestCard } from '/dashboard/js/guestcard.js';
import { GuestForm } from '/dashboard/js/guestform.js';
import { askOnceAtNextClick, notifyIfHidden } from '/dashboard/js/notify.js';
import { forgetToken, storeToken, storedToken, tokenFromFragment } from '/dashboard/js/session.js';
import de from '../i18n/de.js';
import en from '../i18n/en.js';
import { attentionOrder, fill, nearestPlace, placeLabel, splitAttention, todayByResident } from './model.js';
import { givenBody } from './given.js';
import { attentionItem, planItem, residentDay, tabletItem } from './render.js';

const $ = (id) => document.getElementById(id);
const FAST = 2000; // [ms]
const SLOW = 15000; // [ms]
const REMIND_EVERY = 60000; // [ms] beep again while something is open
const STRINGS = { en, de };

function chooseLanguage() {
  const asked = new URLSearchParams(location.search).get('lang');
  if (asked && STRINGS[asked]) return asked;
  return (navigator.language || '').toLowerCase().startsWith('de') ? 'de' : 'en';
}

const lang = chooseLanguage();
const t = STRINGS[lang];

function translate() {
  document.documentElement.lang = lang;
  document.title = t.title;
  for (const node of document.querySelectorAll('[data-t]')) node.textContent = t[node.dataset.t];
  for (const node of document.querySelectorAll('[data-t-label]')) {
    node.setAttribute('aria-label', t[node.dataset.tLabel]);
  }
  $('engineering').href = `/dashboard/?lang=${lang}`;
}

class Ward {
  constructor() {
    this.token = null;
    this.whoami = null;
    this.data = {
      alerts: [], emergencies: [], residents: [], locations: [], occurrences: [], tablets: [], status: null, plan: null,
    };
    this.seen = new Set(); // alert and emergency ids that have beeped
    this.timers = [];
    this.beeper = new Beeper(() => this.soundChanged());
    this.blink = null;
    $('sound-banner').addEventListener('click', () => this.beeper.unlock());
    $('login-form').addEventListener('submit', (ev) => this.login(ev));
    $('token-form').addEventListener('submit', (ev) => this.useToken(ev));
    $('logout').addEventListener('click', () => this.logout());
    $('estop').addEventListener('click', () => this.act(() => this.call('POST', '/stop', { reason: 'ward view' })));
    $('release').addEventListener('click', () => this.act(() => this.call('POST', '/stop/release', {})));
    $('attention-list').addEventListener('click', (ev) => this.clicked(ev));
    $('acked-list').addEventListener('click', (ev) => this.clicked(ev));
    $('reminders-list').addEventListener('click', (ev) => this.givenClicked(ev));
    $('reminders-list').addEventListener('submit', (ev) => this.recordGiven(ev));
    this.giving = null; // the occurrence whose "given" form is open: the list is not redrawn under it
  }

  async call(method, path, body) {
    const init = { method, cache: 'no-store', headers: {} };
    if (this.token) init.headers.Authorization = `Bearer ${this.token}`;
    if (body !== undefined) {
      init.headers['Content-Type'] = 'application/json';
      init.body = JSON.stringify(body);
    }
    const res = await fetch(`/api/v1${path}`, init);
    if (res.status === 204) return null;
    const data = await res.json().catch(() => ({}));
    if (res.status === 401 && path !== '/auth/login') this.logout();
    if (!res.ok) {
      const err = new Error((data.error && data.error.message) || `${res.status}`);
      err.status = res.status;
      err.details = (data.error && data.error.details) || [];
      throw err;
    }
    return data;
  }

  async start() {
    translate();
    const token = tokenFromFragment() || storedToken();
    if (token) await this.signIn(token);
  }

  async signIn(token) {
    this.token = token;
    try {
      this.whoami = await this.call('GET', '/auth/whoami');
    } catch (err) {
      this.token = null;
      $('login-error').textContent = fill(t.login_failed, { message: err.message });
      return;
    }
    storeToken(token);
    setToken(token); // the Guest links card calls the API through the dashboard's api.js
    document.body.classList.remove('logged-out');
    $('login').hidden = true;
    $('logout').hidden = false;
    $('who').textContent = fill(t.signed_in_as, { name: this.whoami.name || this.whoami.role });
    $('who').dataset.role = this.whoami.role;
    this.canAct = this.whoami.role === 'operator';
    $('guests-card').hidden = !this.canAct;
    if (this.canAct && !this.guests) {
      mountGuestCard($('guests-card'));
      this.guests = new GuestForm();
    }
    await Promise.all([this.slow(), this.fast()]);
    this.timers = [setInterval(() => this.fast(), FAST), setInterval(() => this.slow(), SLOW),
      setInterval(() => this.remindOpen(), REMIND_EVERY)];
    this.beeper.probe();
    askOnceAtNextClick();
  }

  async login(ev) {
    ev.preventDefault();
    $('login-error').textContent = '';
    try {
      const body = { username: $('login-user').value, password: $('login-password').value };
      const session = await this.call('POST', '/auth/login', body);
      $('login-password').value = '';
      await this.signIn(session.token);
    } catch (err) {
      $('login-error').textContent = fill(t.login_failed, { message: err.message });
    }
  }

  async useToken(ev) {
    ev.preventDefault();
    $('login-error').textContent = '';
    await this.signIn($('login-token').value.trim());
    $('login-token').value = '';
  }

  logout() {
    if (this.whoami && this.whoami.session && this.token) {
      const headers = { Authorization: `Bearer ${this.token}` };
      fetch('/api/v1/auth/logout', { method: 'POST', headers }).catch(() => {});
    }
    this.timers.forEach(clearInterval);
    this.timers = [];
    this.token = null;
    this.whoami = null;
    setToken(null);
    forgetToken();
    $('guests-card').hidden = true;
    if (this.guests) this.guests.close();
    this.guestResidents = null;
    this.guestPlaces = null;
    document.body.classList.add('logged-out');
    $('login').hidden = false;
    $('logout').hidden = true;
    $('who').textContent = '';
    this.soundChanged();
  }

  async fast() {
    try {
      const [alerts, emergencies, status] = await Promise.all([
        this.call('GET', '/alerts?state=open&state=acknowledged'),
        this.call('GET', '/emergencies?state=open'),
        this.call('GET', '/status'),
      ]);
      Object.assign(this.data, { alerts, emergencies, status });
      this.online(true);
    } catch (err) {
      if (err.status !== 401) this.online(false);
      return;
    }
    this.render();
  }

  async slow() {
    const now = Date.now();
    const from = new Date(now - 36 * 3600e3).toISOString();
    const to = new Date(now + 36 * 3600e3).toISOString();
    const get = (path, fallback) => this.call('GET', path).catch(() => fallback);
    const [residents, locations, occurrences, tablets, plan] = await Promise.all([
      get('/residents', this.data.residents), get('/locations', this.data.locations),
      get(`/reminders/occurrences?from=${encodeURIComponent(from)}&to=${encodeURIComponent(to)}`,
        this.data.occurrences),
      this.canAct ? get('/pairing/tablets', this.data.tablets) : Promise.resolve([]),
      get('/plan/today', this.data.plan),
    ]);
    const places = Array.isArray(locations) ? locations
      : Object.entries(locations.locations || {}).map(([name, pose]) => ({ name, ...pose }));
    Object.assign(this.data, { residents, locations: places, occurrences, tablets, plan });
    this.updateGuests();
    this.render();
  }

  /** The Guest links card gets the residents (with their contacts) and the places when they changed. */
  updateGuests() {
    if (!this.guests) return;
    const residents = JSON.stringify(this.data.residents);
    if (residents !== this.guestResidents) {
      this.guestResidents = residents;
      this.guests.setResidents([...this.data.residents].sort((a, b) => a.name.localeCompare(b.name)));
    }
    const places = JSON.stringify(this.data.locations);
    if (places !== this.guestPlaces) {
      this.guestPlaces = places;
      this.guests.setLocations(Object.fromEntries(this.data.locations.map((l) => [l.name, l])));
    }
  }

  online(ok) {
    $('conn').textContent = ok ? t.online : t.offline;
    $('conn').className = `pill ${ok ? 'pill-ok' : 'pill-off'}`;
  }

  /** Alerts with their emergency, then open emergencies that have no alert yet. */
  items() {
    const { alerts, emergencies, status, locations } = this.data;
    const robotPlace = status && status.pose ? nearestPlace(locations, status.pose.x, status.pose.y) : null;
    const taskId = status && status.task ? status.task.id : null;
    // an emergency's alert_id is a string, an alert's id a number
    const byAlert = new Map(emergencies.filter((e) => e.alert_id !== null).map((e) => [String(e.alert_id), e]));
    const answering = (e) => Boolean(e && e.task_id && e.task_id === taskId); // the robot is on its way there
    const items = alerts.map((a) => {
      const e = byAlert.get(String(a.id));
      const words = (a.texts && a.texts[lang]) || {};
      return {
        kind: a.kind, severity: a.severity, state: a.state, created: a.created,
        resident_id: a.resident_id || (e && e.resident_id), place: a.place || (e && e.place),
        title: words.title || t.kind[a.kind] || a.kind, body: words.body || a.message, alert: a, emergency: e,
        robotPlace: answering(e) ? robotPlace : null,
      };
    });
    const shown = new Set(alerts.map((a) => String(a.id)));
    for (const e of emergencies.filter((x) => x.alert_id === null || !shown.has(String(x.alert_id)))) {
      items.push({ kind: e.kind, severity: 'critical', state: 'open', created: e.created, resident_id: e.resident_id,
        place: e.place, title: t.emergency_kind[e.kind] || e.kind, emergency: e,
        robotPlace: answering(e) ? robotPlace : null });
    }
    return attentionOrder(items);
  }

  render() {
    const residents = new Map(this.data.residents.map((r) => [r.id, r]));
    const ctx = { t, lang, residents, locations: this.data.locations, canAct: this.canAct, giving: this.giving };
    const items = this.items();
    const { open, acknowledged } = splitAttention(items);
    $('attention-list').replaceChildren(...open.map((i) => attentionItem(i, ctx)));
    $('acked-list').replaceChildren(...acknowledged.map((i) => attentionItem(i, ctx)));
    $('attention-count').textContent = String(open.length);
    $('acked-count').textContent = String(acknowledged.length);
    $('acked-part').hidden = acknowledged.length === 0;
    $('attention-card').classList.toggle('has-open', open.length > 0);
    $('attention-empty').hidden = items.length > 0;
    for (const i of open) {
      const key = i.alert ? `a${i.alert.id}` : `e${i.emergency.id}`;
      if (!this.seen.has(key)) {
        this.beep(i.severity);
        const who = residents.get(i.resident_id);
        notifyIfHidden(`${i.title}${who ? ` – ${who.name}` : ''}`, i.body || '', key);
      }
      this.seen.add(key);
    }
    const days = todayByResident(this.data.occurrences, this.data.residents, Date.now() / 1000);
    const order = this.data.residents.filter((r) => days.has(r.id));
    if (!this.giving || !$('reminders-list').querySelector('.given-form')) {
      $('reminders-list').replaceChildren(...order.map((r) => residentDay(r, days.get(r.id), ctx)));
    }
    $('reminders-empty').hidden = order.length > 0;
    const runs = (this.data.plan && this.data.plan.runs) || [];
    $('plan-list').replaceChildren(...runs.map((run) => planItem(run, ctx)));
    $('plan-empty').hidden = runs.length > 0;
    $('tablets-list').replaceChildren(...this.data.tablets.map((tab) => tabletItem(tab, ctx)));
    $('tablets-empty').hidden = this.data.tablets.length > 0;
    this.renderRobot();
    this.soundChanged();
  }

  renderRobot() {
    const s = this.data.status;
    if (!s) return;
    const place = s.pose ? nearestPlace(this.data.locations, s.pose.x, s.pose.y) : null;
    $('robot-where').textContent = place ? fill(t.robot_at, { place: placeLabel(place, lang) }) : t.robot_unknown;
    const battery = s.battery ? fill(t.battery, { percent: Math.round(s.battery.percentage * 100) }) : '';
    const by = s.estop_by ? s.estop_by.replace(/ \((operator|tablet|app)\)$/, '') : ''; // "Maria (operator)"
    const stopped = by ? fill(t.robot_stopped_by, { reason: s.estop_reason || '', name: t.actor[by] || by })
      : fill(t.robot_stopped, { reason: s.estop_reason || '' });
    $('robot-state').textContent = s.estop ? `${stopped} · ${battery}` : battery;
    document.body.classList.toggle('estop-latched', Boolean(s.estop));
    $('release').hidden = !(s.estop && this.canAct);
  }

  beep(severity) {
    if (this.beeper.beep(severity)) $('attention-card').dataset.beeps = String(this.beeper.count);
  }

  remindOpen() {
    const open = this.items().filter((i) => i.state === 'open');
    if (open.length) this.beep(open[0].severity);
  }

  /** Sound blocked while signed in: a banner that cannot be missed, and the title blinks while something is open. */
  soundChanged() {
    const blocked = this.token !== null && !this.beeper.audible;
    $('sound-banner').hidden = !blocked;
    const open = this.token !== null && this.items().some((i) => i.state === 'open');
    if (blocked && open && !this.blink) {
      this.blink = setInterval(() => {
        document.title = document.title === t.title ? `⚠ ${t.kind.emergency}` : t.title;
      }, 1000);
    } else if (!(blocked && open) && this.blink) {
      clearInterval(this.blink);
      this.blink = null;
      document.title = t.title;
    }
    if (!blocked && this.wasBlocked && open) this.remindOpen(); // what was missed sounds now
    this.wasBlocked = blocked;
  }

  async clicked(ev) {
    const b = ev.target.closest('button[data-action]');
    if (!b) return;
    const { action, id } = b.dataset;
    const path = action === 'on_site' ? `/emergencies/${encodeURIComponent(id)}/on_site`
      : `/alerts/${encodeURIComponent(id)}/${action}`;
    b.disabled = true;
    await this.act(() => this.call('POST', path, {}));
  }

  /** "Given…" opens the form under that dose (one at a time); Cancel closes it. */
  givenClicked(ev) {
    const b = ev.target.closest('button[data-action]');
    if (!b || !['given', 'given-cancel'].includes(b.dataset.action)) return;
    this.giving = b.dataset.action === 'given' ? Number(b.dataset.id) : null;
    $('reminders-list').replaceChildren(); // drawn afresh with the form (or without it)
    this.render();
    if (this.giving !== null) $('reminders-list').querySelector('.given-form input').focus();
  }

  /** POST …/given with the time (when changed); the API's error next to the time field, else the list redrawn. */
  async recordGiven(ev) {
    ev.preventDefault();
    const form = ev.target;
    const error = form.querySelector('.form-error');
    const input = form.querySelector('input[name="at"]');
    error.textContent = '';
    input.removeAttribute('aria-invalid');
    try {
      await this.call('POST', `/reminders/occurrences/${form.dataset.occurrence}/given`, givenBody(form));
    } catch (err) {
      error.textContent = fill(t.action_failed, { message: err.message });
      if (err.details.some((d) => d.field === 'at')) input.setAttribute('aria-invalid', 'true');
      return;
    }
    this.giving = null;
    $('reminders-list').replaceChildren();
    await Promise.all([this.slow(), this.fast()]); // its alert is resolved: the list above changes too
  }

  async act(fn) {
    $('message').hidden = true;
    try {
      await fn();
    } catch (err) {
      $('message').textContent = fill(t.action_failed, { message: err.message });
      $('message').hidden = false;
    }
    await this.fast();
  }
}

const ward = new Ward();
ward.start();
