// The Guest links card (operators): make a link for a resident (who, when — once within up to 24 h or recurring
// visiting hours on the resident's wall clock —, call length, one or many calls, PIN, what the guest may do), show
// it once with Copy and its QR code, list the resident's links with their uses, and revoke one. The same component
// runs on the dashboard and on the ward view (guestcard.js gives both the markup).

import { request } from './api.js';
import {
  checkedValues, clearErrors, clearOnEdit, el, fillCheckList, lang, listRow, numberOf, placeName, submitForm, t,
} from './formkit.js';
import { describe } from './reminderform.js';
import { DAYS, PickError, buildSchedule } from './rrule.js';

const $ = (id) => document.getElementById(id);
const pad = (n) => String(n).padStart(2, '0');
const localDate = (d = new Date()) => `${d.getFullYear()}-${pad(d.getMonth() + 1)}-${pad(d.getDate())}`;
const localMinute = (d = new Date()) => `${localDate(d)}T${pad(d.getHours())}:${pad(d.getMinutes())}`;
const minutesOf = (hhmm) => (/^\d\d:\d\d$/.test(hhmm) ? Number(hhmm.slice(0, 2)) * 60 + Number(hhmm.slice(3)) : NaN);
const when = (iso) => (iso ? new Date(iso).toLocaleString(lang() === 'de' ? 'de-DE' : 'en-GB', {
  weekday: 'short', day: 'numeric', month: 'short', hour: '2-digit', minute: '2-digit', hourCycle: 'h23' }) : '');

export class GuestForm {
  constructor() {
    this.form = $('guest-form');
    clearOnEdit(this.form);
    this.residents = [];
    this.locations = {};
    $('gf-days').replaceChildren(...DAYS.map((d, i) => {
      const label = el('label', { class: 'toggle' });
      label.append(el('input', { type: 'checkbox', value: d }), ` ${t('days.short').split(',')[i]}`);
      return label;
    }));
    $('guest-add').addEventListener('click', () => this.open());
    $('guest-cancel').addEventListener('click', () => this.close());
    $('guest-resident').addEventListener('change', () => this.load());
    $('gf-contact').addEventListener('change', () => {
      if ($('gf-contact').value) $('gf-name').value = $('gf-contact').value;
    });
    for (const id of ['gf-when', 'gf-repeat']) $(id).addEventListener('change', () => this.toggle());
    this.form.addEventListener('input', () => this.summary());
    this.form.addEventListener('submit', (e) => {
      e.preventDefault();
      this.save();
    });
    $('guest-copy').addEventListener('click', () => this.copy());
    $('guest-done').addEventListener('click', () => { $('guest-made').hidden = true; });
  }

  get resident() {
    return this.residents.find((r) => r.id === $('guest-resident').value) || null;
  }

  setResidents(residents) {
    this.residents = residents;
    const chosen = $('guest-resident').value;
    $('guest-resident').replaceChildren(...residents.map((r) => new Option(r.name, r.id)));
    if (residents.some((r) => r.id === chosen)) $('guest-resident').value = chosen;
    $('guest-add').disabled = !residents.length;
    $('guests-state').textContent = residents.length ? '' : t('residents.none');
    this.load();
  }

  setLocations(locations) {
    this.locations = locations || {};
    if (!this.form.hidden) this.fillPlaces(this.checkedPlaces());
  }

  fillPlaces(checked) {
    const names = Object.keys(this.locations).sort((a, b) => a.localeCompare(b));
    fillCheckList($('gf-places'), names, checked, t('residents.noPlaces'), (n) => placeName(n, this.locations[n]));
  }

  checkedPlaces() {
    return checkedValues($('gf-places'));
  }

  open() {
    const r = this.resident;
    if (!r) return;
    clearErrors(this.form);
    $('guest-made').hidden = true;
    const contacts = r.contacts || [];
    $('gf-contact').replaceChildren(new Option(t('guests.someone'), ''),
      ...contacts.map((c) => new Option(c.relation ? `${c.name} (${c.relation})` : c.name, c.name)));
    $('gf-name').value = '';
    $('gf-from').value = localMinute();
    $('gf-date').value = localDate();
    $('gf-pin').value = '';
    $('gf-notes').value = '';
    $('gf-single').checked = false;
    $('gf-drive').checked = false;
    $('gf-height').checked = false;
    this.fillPlaces([]);
    this.toggle();
    this.form.hidden = false;
    $('gf-contact').focus();
  }

  close() {
    this.form.hidden = true;
  }

  /** Show the fields of the chosen "when"; only the shown "valid for" carries the API's field name. */
  toggle() {
    const mode = $('gf-when').value;
    const weekly = $('gf-repeat').value === 'weekly';
    for (const node of this.form.querySelectorAll('[data-when]')) {
      node.hidden = node.dataset.when !== mode || (node.dataset.repeat === 'weekly' && !weekly);
    }
    $('gf-for').dataset.field = mode === 'once' ? 'valid_for' : '';
    $('gf-weeks').dataset.field = mode === 'hours' ? 'valid_for' : '';
    this.summary();
  }

  pick() {
    return { date: $('gf-date').value, times: [$('gf-start').value], repeat: $('gf-repeat').value,
      days: checkedValues($('gf-days')) };
  }

  summary() {
    const out = $('gf-summary');
    if ($('gf-when').value !== 'hours') {
      out.textContent = '';
      return;
    }
    const pick = this.pick();
    out.textContent = pick.date && $('gf-start').value && $('gf-end').value
      ? `${t('guests.summary')}: ${describe({ ...pick, times: [`${$('gf-start').value}–${$('gf-end').value}`] })}`
      : '';
  }

  /** {body} for POST /guests, or {local: [field, message]} for a field the page can judge itself. */
  body() {
    const r = this.resident;
    const length = numberOf($('gf-length'));
    if (length === null || Number.isNaN(length)) return { local: ['call_length', t('error.number')] };
    const body = {
      resident_id: r.id, name: $('gf-name').value.trim(), call_length: length * 60,
      single_use: $('gf-single').checked, notes: $('gf-notes').value,
      permissions: { drive: $('gf-drive').checked, tablet_height: $('gf-height').checked,
        locations: this.checkedPlaces() },
    };
    if ($('gf-contact').value) body.contact = $('gf-contact').value;
    if ($('gf-pin').value.trim()) body.pin = $('gf-pin').value.trim();
    if ($('gf-when').value === 'once') {
      const hours = numberOf($('gf-for'));
      if (hours === null || Number.isNaN(hours)) return { local: ['valid_for', t('error.number')] };
      body.valid_for = hours * 3600;
      if ($('gf-from').value) body.valid_from = new Date($('gf-from').value).toISOString();
      return { body };
    }
    const days = numberOf($('gf-weeks'));
    if (days === null || Number.isNaN(days)) return { local: ['valid_for', t('error.number')] };
    const from = minutesOf($('gf-start').value);
    const to = minutesOf($('gf-end').value);
    if (Number.isNaN(from) || Number.isNaN(to) || to <= from) {
      return { local: ['hours.duration', t('guests.badHours')] };
    }
    try {
      const { start, rrule } = buildSchedule(this.pick());
      body.hours = { start, rrule, duration: (to - from) * 60 };
    } catch (err) {
      if (!(err instanceof PickError)) throw err;
      return { local: [err.field.replace('schedule', 'hours'), t(err.key)] };
    }
    body.valid_for = days * 86400;
    const first = new Date(`${$('gf-date').value}T00:00`);
    if (first > new Date()) body.valid_from = first.toISOString(); // the link opens with its first day
    return { body };
  }

  async save() {
    const made = await submitForm(this.form, () => this.body(), (body) => request('POST', '/guests', body));
    if (!made) return;
    this.close();
    this.showMade(made);
    this.load();
  }

  showMade(made) {
    $('guest-made-title').textContent = t('guests.made', { name: made.name });
    $('guest-url').value = made.url;
    $('guest-qr').src = made.qr_svg;
    $('guest-qr').alt = t('guests.qr', { name: made.name });
    $('guest-copied').textContent = '';
    $('guest-made').hidden = false;
    $('guest-url').focus();
    $('guest-url').select();
  }

  async copy() {
    const input = $('guest-url');
    try {
      await navigator.clipboard.writeText(input.value);
    } catch {
      input.select();
      document.execCommand('copy'); // an http:// page on the LAN has no Clipboard API
    }
    $('guest-copied').textContent = t('guests.copied');
  }

  async load() {
    const r = this.resident;
    if (!r) {
      $('guest-rows').replaceChildren();
      return;
    }
    try {
      const links = await request('GET', `/guests?resident_id=${encodeURIComponent(r.id)}`);
      links.sort((a, b) => (a.created < b.created ? 1 : -1));
      $('guest-rows').replaceChildren(...links.map((link) => this.row(link)));
      if (!links.length) $('guests-state').textContent = t('guests.none');
      else if ($('guests-state').textContent === t('guests.none')) $('guests-state').textContent = '';
    } catch (err) {
      $('guests-state').textContent = err.message;
    }
  }

  row(link) {
    const state = link.revoked ? t('guests.revoked', { time: when(link.revoked) })
      : new Date(link.valid_until) <= new Date() ? t('guests.expired')
        : link.open_now ? t('guests.openUntil', { time: when(link.open_until) })
          : link.next_open ? t('guests.nextOpen', { time: when(link.next_open) }) : t('guests.expired');
    const meta = [state, t('guests.usesCount', { n: link.uses }), link.pin ? t('guests.withPin') : '',
      link.single_use ? t('guests.single') : ''].filter(Boolean).join(' · ');
    const log = el('ol', { class: 'guest-uses', hidden: '' });
    const show = (b) => this.showUses(link, log, b);
    const buttons = [[t('guests.showUses'), `${t('guests.showUses')} ${link.name}`, show]];
    if (!link.revoked) {
      buttons.push([t('guests.revoke'), `${t('guests.revoke')} ${link.name}`, () => this.revoke(link),
        { cls: 'small quiet', twoStep: true }]);
    }
    const li = listRow(link.id, link.name, meta, buttons, 'form-row guest-row');
    li.querySelector('button').setAttribute('aria-expanded', 'false');
    li.append(log);
    return li;
  }

  async showUses(link, log, button) {
    if (!log.hidden) {
      log.hidden = true;
      button.setAttribute('aria-expanded', 'false');
      return;
    }
    try {
      const uses = await request('GET', `/guests/${encodeURIComponent(link.id)}/uses`);
      log.replaceChildren(...uses.map((u) => el('li', {}, `${when(u.t)} ${t(`use.${u.event}`)}${
        u.detail.location ? `: ${u.detail.location}` : ''}`)));
      log.hidden = false;
      button.setAttribute('aria-expanded', 'true');
    } catch (err) {
      $('guests-state').textContent = err.message;
    }
  }

  async revoke(link) {
    try {
      await request('DELETE', `/guests/${encodeURIComponent(link.id)}`);
      $('guests-state').textContent = t('guests.revokedNow', { name: link.name });
      this.load();
    } catch (err) {
      $('guests-state').textContent = t('form.failed', { message: err.message });
    }
  }
}
