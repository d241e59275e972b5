// The ward view's DOM: one item per alert or emergency (resident, room large, place by name, local time, buttons),
// today's reminders per resident with their history, the tablets and the robot. Text comes from the string table.

import { canGive, givenForm, noteOf } from './given.js';
import { clock, fill, placeLabel, placeOf } from './model.js';

export function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined && text !== null) e.textContent = text;
  return e;
}

function button(label, action, id, cls) {
  const b = el('button', cls, label);
  b.type = 'button';
  b.dataset.action = action;
  b.dataset.id = String(id);
  return b;
}

/** One thing that needs attention: an alert (with its emergency, if any) or an emergency without an alert yet. */
export function attentionItem(item, ctx) {
  const { t, residents, locations, lang, canAct } = ctx;
  const resident = residents.get(item.resident_id);
  const zone = resident ? resident.timezone : undefined;
  const li = el('li', `item item-${item.severity} item-${item.state}`);
  li.dataset.kind = item.kind;
  if (item.alert) li.dataset.alertId = String(item.alert.id);
  if (item.emergency) li.dataset.emergencyId = item.emergency.id;
  const room = el('div', 'room');
  const roomPlace = resident && resident.room
    ? locations.find((l) => l.name === resident.room) || { name: resident.room } : null;
  room.append(el('span', 'room-label', t.room),
    el('span', 'room-number', roomPlace ? placeLabel(roomPlace, lang) : t.no_room));
  const body = el('div', 'item-body');
  const head = el('p', 'item-head');
  const raised = fill(t.raised_at, { time: clock(item.created, zone, t.locale) });
  head.append(el('span', `severity severity-${item.severity}`, t.severity[item.severity] || item.severity),
    el('strong', 'item-title', item.title), el('span', 'item-time', raised));
  body.append(head, el('p', 'resident-name', resident ? resident.name : t.nobody));
  const where = placeOf(item.place, locations);
  const lines = [];
  if (where) lines.push(fill(t.at_place, { place: placeLabel(where, lang) }));
  if (item.robotPlace) lines.push(fill(t.robot_place, { place: placeLabel(item.robotPlace, lang) }));
  if (item.emergency) lines.push(t.emergency_state[item.emergency.state] || item.emergency.state);
  if (lines.length) body.append(el('p', 'item-where', lines.join(' · ')));
  if (item.body) body.append(el('p', 'item-message', item.body));
  if (item.alert && item.alert.state === 'acknowledged') {
    const at = Date.parse(item.alert.acknowledged_at) / 1000;
    const name = t.actor[item.alert.acknowledged_by] || item.alert.acknowledged_by;
    const acked = fill(t.acked_by, { name, time: clock(at, zone, t.locale) });
    body.append(el('p', 'item-acked', acked));
  }
  li.append(room, body);
  if (canAct) {
    const buttons = el('div', 'item-buttons');
    if (item.alert && item.alert.state === 'open') buttons.append(button(t.ack, 'ack', item.alert.id, 'primary big'));
    if (item.emergency && !['staff_on_site', 'resolved', 'nobody_found', 'canceled'].includes(item.emergency.state)) {
      buttons.append(button(t.on_site, 'on_site', item.emergency.id, 'secondary'));
    }
    if (item.alert) buttons.append(button(t.resolve, 'resolve', item.alert.id, 'secondary'));
    li.append(buttons);
  }
  return li;
}

/** A resident's reminders of today: time, title, state, what staff noted ("given by …"), the history in a
 * disclosure; for nurses "Given…" on a dose that is due and not answered (``ctx.giving``: the one being recorded). */
export function residentDay(resident, occurrences, ctx) {
  const { t, lang, canAct, giving } = ctx;
  const zone = resident ? resident.timezone : undefined;
  const box = el('article', 'resident-day');
  box.dataset.resident = resident ? resident.id : '';
  box.append(el('h3', null, resident ? resident.name : t.nobody));
  const list = el('ul', 'day-list');
  for (const o of occurrences) {
    const li = el('li', `occ occ-${o.state}`);
    li.dataset.occurrence = String(o.id);
    const line = el('p', 'occ-line');
    line.append(el('span', 'occ-time', clock(Date.parse(o.due) / 1000, zone, t.locale)),
      el('span', 'occ-title', o.title), el('span', `occ-state state-${o.state}`, t.state[o.state] || o.state));
    if (canAct && canGive(o, Date.now() / 1000) && giving !== o.id) {
      const give = button(t.given, 'given', o.id, 'secondary');
      give.setAttribute('aria-label', fill(t.given_label, { title: o.title }));
      line.append(give);
    }
    li.append(line);
    const note = noteOf(o, lang);
    if (note) li.append(el('p', 'occ-note', note));
    if (giving === o.id) li.append(givenForm(o, zone, t));
    if (o.history && o.history.length) {
      const details = el('details', 'occ-history');
      details.append(el('summary', null, t.history));
      const steps = el('ol');
      for (const h of o.history) {
        const who = h.by && h.by !== 'scheduler' ? ` ${fill(t.by, { name: t.actor[h.by] || h.by })}` : '';
        const at = clock(Date.parse(h.at) / 1000, zone, t.locale);
        steps.append(el('li', null, `${at} ${t.state[h.state] || h.state}${who}`));
      }
      details.append(steps);
      li.append(details);
    }
    list.append(li);
  }
  box.append(list);
  return box;
}

/** A paired tablet: online or offline, and when it was last seen (local 24 h). */
export function tabletItem(tab, ctx) {
  const { t } = ctx;
  const li = el('li', 'tablet');
  li.dataset.online = tab.online ? 'yes' : 'no';
  const seen = tab.last_seen ? fill(t.last_seen, { time: clock(Date.parse(tab.last_seen) / 1000, undefined, t.locale) })
    : t.never_seen;
  li.append(el('span', `presence presence-${tab.online ? 'on' : 'off'}`, tab.online ? t.online_yes : t.online_no),
    el('span', 'tablet-label', tab.label), el('span', 'muted', seen));
  return li;
}

/** One planned job of today: its local time, name, what happened in words, and why (skipped, failed, waiting). */
export function planItem(run, ctx) {
  const { t } = ctx;
  const li = el('li', `plan-run plan-${run.state}`);
  li.dataset.state = run.state;
  li.append(el('span', 'plan-time', run.local), el('strong', 'plan-name', run.name),
    el('span', `plan-state plan-state-${run.state}`, t.plan_state[run.state] || run.state));
  if (run.reason) li.append(el('span', 'muted plan-reason', run.reason));
  return li;
}
