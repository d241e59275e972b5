// The dashboard's care services card (operators): guide a resident, fetch and carry, a drinks round; the running
// service task's question with answer buttons (staff load the item); the recent outcomes of the residents' history.
// Self-contained like tablets.js: it starts when the dashboard signs in and stops when it signs out.

import { clearErrors, clearOnEdit, el, showApiError, t, translate } from './formkit.js';
import { request } from './api.js';
import { follow as followTopic } from './stream.js';

const $ = (id) => document.getElementById(id);
const REFRESH = 3000; // [ms]
const TYPES = new Set(['guide', 'transport', 'drinks_round']);
const QUESTION = { loading: 'load', 'handing over': 'take', offering: 'offer' };
const ANSWERS = { load: ['loaded', 'refused'], take: ['taken', 'refused'], offer: ['taken', 'refused'] };

function options(select, items) {
  const keep = select.value;
  select.replaceChildren(...items.map(([value, label]) => el('option', { value }, label)));
  if (items.some(([value]) => value === keep)) select.value = keep;
}

class ServicesPanel {
  constructor() {
    this.running = false;
    this.timer = null;
    this.residents = [];
    for (const [id, build] of [['guide-form', () => this.guideBody()], ['transport-form', () => this.transportBody()],
      ['drinks-form', () => this.drinksBody()]]) {
      const form = $(id);
      clearOnEdit(form);
      form.addEventListener('submit', (e) => {
        e.preventDefault();
        this.submit(form, build());
      });
    }
    translate($('services-card'));
  }

  guideBody() {
    return { type: 'guide', resident: $('guide-resident').value, to: $('guide-to').value };
  }

  transportBody() {
    return { type: 'transport', from: $('transport-from').value, to: $('transport-to').value,
      item: $('transport-item').value.trim(), needs_confirmation: $('transport-confirm').checked };
  }

  drinksBody() {
    return { type: 'drinks_round', residents: this.residents.map((r) => r.id),
      item: $('drinks-item').value.trim() || t('services.drinks') };
  }

  async submit(form, body) {
    clearErrors(form);
    try {
      const task = await request('POST', '/tasks', body);
      $('services-question').textContent = t('services.queued', { type: t(`services.t.${task.type}`), id: task.id });
    } catch (err) {
      for (const d of err.details || []) d.field = d.field.replace(/^(guide|transport|drinks_round)\./, ''); // the tag
      showApiError(form, err);
    }
  }

  async start() {
    if (this.running) return; // every class change of the body calls this, also while whoami is on its way
    this.running = true;
    let role = null;
    try {
      role = (await request('GET', '/auth/whoami')).role;
    } catch {
      role = null;
    }
    if (!this.running) return;
    $('services-card').hidden = role !== 'operator';
    if (role !== 'operator') return;
    this.unfollow = followTopic('residents', (d) => this.onResident(d), () => this.loadResidents()); // pushed, not polled
    await this.loadResidents();
    this.timer = setInterval(() => this.refresh(), REFRESH);
  }

  stop() {
    this.running = false;
    clearInterval(this.timer);
    this.timer = null;
    if (this.unfollow) this.unfollow();
    this.unfollow = null;
  }

  async loadResidents() {
    try {
      this.residents = await request('GET', '/residents');
    } catch {
      return; // signed out: start() loads them again
    }
    this.refresh();
  }

  onResident(data) {
    const id = data.event === 'deleted' ? data.id : data.resident.id;
    const others = this.residents.filter((r) => r.id !== id);
    this.residents = data.event === 'deleted' ? others : [...others, data.resident];
    this.refresh();
  }

  async refresh() {
    try {
      const residents = [...this.residents].sort((a, b) => a.name.localeCompare(b.name));
      const [locations, tasks, history] = await Promise.all([
        request('GET', '/locations'), request('GET', '/tasks'), request('GET', '/services/history?limit=10')]);
      const places = Object.keys(locations.locations || locations).sort().map((n) => [n, n]);
      const people = residents.map((r) => [r.id, r.name]);
      options($('guide-resident'), people);
      options($('guide-to'), places);
      options($('transport-from'), places);
      options($('transport-to'), [...places, ...people]);
      this.showTask(tasks.tasks.find((task) => TYPES.has(task.type) && task.state === 'running'));
      this.showHistory(history, new Map(people));
    } catch {
      // signed out or the services are off: the next refresh tries again
    }
  }

  showTask(task) {
    const box = $('services-answers');
    if (!task) {
      $('services-question').textContent = t('services.idle');
      box.replaceChildren();
      return;
    }
    const type = t(`services.t.${task.type}`);
    const q = QUESTION[task.progress.phase];
    if (!q) {
      $('services-question').textContent = t('services.running', { type, id: task.id, phase: task.progress.phase });
      box.replaceChildren();
      return;
    }
    const vars = { item: task.item || task.progress.item || '', from: task.from || '', to: task.to || '' };
    $('services-question').textContent = t('services.asks', { type, id: task.id, question: t(`services.q.${q}`, vars) });
    box.replaceChildren(...ANSWERS[q].map((a) => {
      const b = el('button', { type: 'button', class: a === 'refused' ? 'quiet' : 'primary', 'data-answer': a },
        t(`services.a.${a}`));
      b.addEventListener('click', () => request('POST', `/services/tasks/${task.id}/answer`, { answer: a })
        .catch(() => {}).then(() => this.refresh()));
      return b;
    }));
  }

  showHistory(rows, names) {
    const list = $('services-history');
    if (!rows.length) {
      list.replaceChildren(el('li', { class: 'hint' }, t('services.none')));
      return;
    }
    list.replaceChildren(...rows.map((r) => el('li', {},
      `${r.at.slice(11, 16)} · ${t(`services.t.${r.service}`)} · ${names.get(r.resident_id) || r.resident_id || '–'}`
      + ` · ${r.outcome}${r.detail ? ` (${r.detail})` : ''}`)));
  }
}

const panel = new ServicesPanel();
const follow = () => (document.body.classList.contains('logged-out') ? panel.stop() : panel.start());
new MutationObserver(follow).observe(document.body, { attributes: true, attributeFilter: ['class'] });
follow();
