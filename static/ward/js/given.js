// "Given by <name> at <time>": which doses a nurse may record as given (open or escalated, and due), the little
// form that asks when (hh:mm on the resident's clock, default now), and the line that shows it in the list.

import { clock } from './model.js';

function el(tag, cls, text) {
  const e = document.createElement(tag);
  if (cls) e.className = cls;
  if (text !== undefined) e.textContent = text;
  return e;
}

const GIVABLE = new Set(['scheduled', 'delivering', 'shown', 'snoozed', 'escalated', 'missed']);

/** Whether occurrence ``o`` may be recorded as given at UNIX time ``now`` [s]: open or escalated, and due. */
export function canGive(o, now) {
  return GIVABLE.has(o.state) && Date.parse(o.due) / 1000 <= now;
}

/** The words of the latest history line that has them (e.g. "given by Schwester Maria at 08:40"), else null. */
export function noteOf(o, lang) {
  const said = [...(o.history || [])].reverse().find((h) => h.texts);
  return said ? said.texts[lang] || said.texts.en || null : null;
}

/** The form under an occurrence: "Given at" (hh:mm, now on the resident's clock), Record, Cancel, its error line. */
export function givenForm(o, zone, t) {
  const form = el('form', 'given-form');
  form.dataset.occurrence = String(o.id);
  const now = clock(Date.now() / 1000, zone, t.locale);
  const label = el('label', 'given-at');
  const input = el('input');
  Object.assign(input, { name: 'at', value: now, required: true, maxLength: 5, size: 5, autocomplete: 'off' });
  Object.assign(input.dataset, { field: 'at', now });
  input.setAttribute('inputmode', 'numeric');
  input.setAttribute('pattern', '([01][0-9]|2[0-3]):[0-5][0-9]');
  label.append(el('span', null, t.given_at), input);
  const record = el('button', 'primary', t.given_record);
  record.type = 'submit';
  const cancel = el('button', 'secondary', t.given_cancel);
  cancel.type = 'button';
  cancel.dataset.action = 'given-cancel';
  const error = el('p', 'form-error');
  error.setAttribute('role', 'alert');
  form.append(label, record, cancel, error);
  return form;
}

/** What the form sends: ``at`` only when the nurse changed the time (else the server's now). */
export function givenBody(form) {
  const input = form.querySelector('input[name="at"]');
  return input.value === input.dataset.now ? {} : { at: input.value };
}
