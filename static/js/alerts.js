// Alerts on the dashboard: the open and acknowledged alerts, live from the WebSocket topic "alerts" (followed over
// the page's one socket, stream.js), a WebAudio beep when one is raised or escalated (and again every minute while
// any is open), acknowledge / resolve buttons. It starts when the dashboard signs in (body loses "logged-out") and
// stops when it signs out. What people read is the alert's words in the dashboard's language (``texts``, from the
// server's phrase book); the engineers' ``message`` stays one click away under "Technical detail".

import { api } from './api.js';
import { Beeper } from './beeper.js';
import { lang, t } from './formkit.js';
import { askOnceAtNextClick, notifyIfHidden } from './notify.js';
import { follow as followTopic } from './stream.js';

const $ = (id) => document.getElementById(id);
const REMIND_EVERY = 60000; // [ms] beep again while an alert is open
const SOUND_KEY = 'mobika.alerts.sound';
const KIND = {
  fall: 'Fall', help: 'Help request', emergency: 'Emergency', reminder_unconfirmed: 'Reminder not confirmed',
  reminder_declined: 'Reminder declined', reminder_undeliverable: 'Dose cannot be brought',
  resident_not_found: 'Resident not found', robot_stuck: 'Robot stuck', localization_lost: 'Localization lost',
  battery_critical: 'Battery critical', device_fault: 'Device fault', robot_restarted: 'Robot restarted',
};

/** The alert's words in the page's language: {title, body, resident, place}, from its ``texts`` when it has them. */
export function wordsOf(a) {
  const w = (a.texts && (a.texts[lang()] || a.texts.en)) || {};
  return {
    title: w.title || KIND[a.kind] || a.kind, body: w.body || a.message, resident: w.resident || a.resident_id,
    place: w.place || placeText(a.place),
  };
}

function placeText(place) {
  if (!place) return '';
  if (place.location) return place.location;
  return `x ${place.x.toFixed(1)} m, y ${place.y.toFixed(1)} m`;
}

function timeText(iso) {
  const d = new Date(iso);
  const opts = { hour: '2-digit', minute: '2-digit', second: '2-digit', hourCycle: 'h23' };
  return Number.isNaN(d.getTime()) ? iso : d.toLocaleTimeString([], opts);
}

const RANK = { critical: 0, warning: 1, info: 2 };

class AlertsPanel {
  constructor() {
    this.alerts = new Map(); // id -> alert (open or acknowledged)
    this.beeper = new Beeper(() => this.soundChanged(), () => $('alerts-sound').checked);
    this.blink = null;
    this.unfollow = null;
    this.running = false;
    this.remind = null;
    this.canAct = false;
    const sound = $('alerts-sound');
    sound.checked = localStorage.getItem(SOUND_KEY) !== 'off';
    sound.addEventListener('change', () => {
      localStorage.setItem(SOUND_KEY, sound.checked ? 'on' : 'off');
      this.soundChanged();
    });
    $('sound-banner').addEventListener('click', () => this.beeper.unlock());
    $('alert-list').addEventListener('click', (ev) => this.clicked(ev));
  }

  async start() {
    if (this.running) return;
    this.running = true;
    this.canAct = $('role').textContent === 'operator';
    try {
      await this.load();
    } catch (err) {
      this.running = false;
      $('alerts-empty').textContent = err.status === 403 ? 'Alerts are not shown to this role.' : `Alerts: ${err.message}`;
      return;
    }
    if (!this.running) return; // signed out while loading
    // after every (re)connect: alerts may have changed while disconnected
    this.unfollow = followTopic('alerts', (data) => this.receive(data), () => this.load().catch(() => {}));
    this.remind = setInterval(() => this.remindOpen(), REMIND_EVERY);
    this.beeper.probe();
    askOnceAtNextClick();
  }

  /** Sound wanted but blocked: a banner that cannot be missed, and the tab title blinks while alerts are open. */
  soundChanged() {
    const blocked = this.running && $('alerts-sound').checked && !this.beeper.audible;
    $('sound-banner').hidden = !blocked;
    document.body.classList.toggle('sound-blocked', blocked);
    const open = [...this.alerts.values()].some((a) => a.state === 'open');
    this.blinkTitle(blocked && open);
    if (!blocked && this.wasBlocked && open) this.remindOpen(); // unblocked: what was missed sounds now
    this.wasBlocked = blocked;
  }

  blinkTitle(on) {
    if (on && !this.blink) {
      const title = document.title;
      this.title = title;
      this.blink = setInterval(() => {
        document.title = document.title === title ? '⚠ ALERT – sound is off' : title;
      }, 1000);
    } else if (!on && this.blink) {
      clearInterval(this.blink);
      this.blink = null;
      document.title = this.title;
    }
  }

  stop() {
    this.running = false;
    clearInterval(this.remind);
    this.soundChanged();
    if (this.unfollow) this.unfollow();
    this.unfollow = null;
    this.alerts.clear();
    this.render();
  }

  async load() {
    const list = await api.alerts('?state=open&state=acknowledged');
    this.alerts = new Map(list.map((a) => [a.id, a]));
    this.render();
    this.soundChanged();
  }

  receive(data) {
    const { event, alert } = data;
    if (alert.state === 'resolved') this.alerts.delete(alert.id);
    else this.alerts.set(alert.id, alert);
    this.render();
    const sounds = event === 'raised' || (event === 'escalated' && data.step && data.step.n > 0);
    if (sounds && alert.state === 'open') {
      this.beep(alert.severity);
      const words = wordsOf(alert);
      if (event === 'raised') notifyIfHidden(words.title, words.body, `alert-${alert.id}`);
    }
    this.soundChanged();
  }

  remindOpen() {
    const open = [...this.alerts.values()].filter((a) => a.state === 'open');
    if (open.length) this.beep(open.sort((a, b) => RANK[a.severity] - RANK[b.severity])[0].severity);
  }

  beep(severity) {
    if (this.beeper.beep(severity)) $('alerts-card').dataset.beeps = String(this.beeper.count);
  }

  async clicked(ev) {
    const button = ev.target.closest('button[data-action]');
    if (!button) return;
    button.disabled = true;
    const { action, id } = button.dataset;
    try {
      const alert = await api.alertAction(id, action);
      if (alert.state === 'resolved') this.alerts.delete(alert.id);
      else this.alerts.set(alert.id, alert);
      this.render();
    } catch (err) {
      button.disabled = false;
      $('alerts-empty').hidden = false;
      $('alerts-empty').textContent = t('alerts.failed', { message: err.message });
    }
  }

  render() {
    const list = $('alert-list');
    const sorted = [...this.alerts.values()].sort(
      (a, b) => (a.state === b.state ? 0 : a.state === 'open' ? -1 : 1) || RANK[a.severity] - RANK[b.severity] || b.id - a.id,
    );
    list.replaceChildren(...sorted.map((a) => this.item(a)));
    const open = sorted.filter((a) => a.state === 'open').length;
    $('alerts-count').textContent = String(open);
    $('alerts-count').className = `pill ${open ? 'pill-off' : 'pill-ok'}`;
    $('alerts-card').classList.toggle('alerts-open', open > 0);
    $('alerts-empty').hidden = sorted.length > 0;
    if (!sorted.length) $('alerts-empty').textContent = t('alerts.none');
  }

  item(a) {
    const words = wordsOf(a);
    const li = document.createElement('li');
    li.className = `alert alert-${a.severity} alert-${a.state}`;
    li.dataset.id = String(a.id);
    const head = document.createElement('div');
    head.className = 'alert-head';
    const kind = document.createElement('strong');
    kind.textContent = words.title;
    const when = document.createElement('span');
    when.className = 'muted';
    when.textContent = timeText(a.created_at);
    head.append(kind, when);
    const text = document.createElement('p');
    text.className = 'alert-message';
    text.textContent = words.body;
    const meta = document.createElement('p');
    meta.className = 'alert-meta muted';
    meta.textContent = [words.resident && t('alerts.resident', { name: words.resident }), words.place,
      a.state === 'acknowledged' && t('alerts.acked', { name: a.acknowledged_by, time: timeText(a.acknowledged_at) })]
      .filter(Boolean).join(' · ');
    li.append(head, text, meta);
    if (words.body !== a.message) li.append(technical(a.message));
    if (this.canAct) {
      const buttons = document.createElement('div');
      buttons.className = 'alert-buttons';
      if (a.state === 'open') buttons.append(button('ack', a.id, t('alerts.ack'), 'primary'));
      buttons.append(button('resolve', a.id, t('alerts.resolve'), 'secondary'));
      li.append(buttons);
    }
    return li;
  }
}

/** The engineers' own line (the API's ``message``), folded away. */
export function technical(message) {
  const box = document.createElement('details');
  box.className = 'alert-tech';
  const summary = document.createElement('summary');
  summary.textContent = t('alerts.technical');
  const text = document.createElement('p');
  text.className = 'alert-tech-text';
  text.textContent = message;
  box.append(summary, text);
  return box;
}

function button(action, id, label, cls) {
  const b = document.createElement('button');
  b.type = 'button';
  b.className = cls;
  b.dataset.action = action;
  b.dataset.id = String(id);
  b.textContent = label;
  return b;
}

const panel = new AlertsPanel();
const follow = () => (document.body.classList.contains('logged-out') ? panel.stop() : panel.start());
new MutationObserver(follow).observe(document.body, { attributes: true, attributeFilter: ['class'] });
follow();
