// Shared pieces of the forms of the dashboard and the ward view: the page's words (formstrings.js), an element
// builder, check-box lists, list rows, and the API's 422 shown next to the field it names
// ({"details": [{"field": "contacts.0.email", "message"}]}).

import { STRINGS } from './formstrings.js';

/** The page's language: ?lang= in the address, else <html lang> (read when asked: a page may set it at start). */
export function lang() {
  const asked = new URLSearchParams(location.search).get('lang') || document.documentElement.lang || 'en';
  return STRINGS[asked.slice(0, 2)] ? asked.slice(0, 2) : 'en';
}

/** The string ``key`` in the page's language with ``{name}`` placeholders filled from ``vars``. */
export function t(key, vars = {}) {
  const text = STRINGS[lang()][key] ?? STRINGS.en[key] ?? key;
  return text.replace(/\{(\w+)\}/g, (m, name) => (name in vars ? String(vars[name]) : m));
}

/** Every [data-i18n] element under ``root`` gets its text in the page's language ([data-i18n-placeholder]: its
 * placeholder, [data-i18n-label]: its aria-label). */
export function translate(root = document) {
  for (const node of root.querySelectorAll('[data-i18n]')) node.textContent = t(node.dataset.i18n);
  for (const node of root.querySelectorAll('[data-i18n-placeholder]')) {
    node.placeholder = t(node.dataset.i18nPlaceholder);
  }
  for (const node of root.querySelectorAll('[data-i18n-label]')) {
    node.setAttribute('aria-label', t(node.dataset.i18nLabel));
  }
}

export function el(tag, attrs = {}, text) {
  const e = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (k === 'class') e.className = v;
    else if (k === 'data') Object.assign(e.dataset, v);
    else e.setAttribute(k, v);
  }
  if (text !== undefined) e.textContent = text;
  return e;
}

/** A field's error goes away as soon as the field is changed. */
export function clearOnEdit(form) {
  const clear = (e) => {
    const field = e.target.closest('[aria-invalid]');
    if (!field) return;
    const error = document.getElementById(field.getAttribute('aria-describedby'));
    if (error) error.remove();
    field.removeAttribute('aria-invalid');
    field.removeAttribute('aria-describedby');
  };
  form.addEventListener('input', clear);
  form.addEventListener('change', clear);
}

/** Remove the field errors of ``form`` and empty its form-level error line. */
export function clearErrors(form) {
  for (const p of form.querySelectorAll('.field-error')) p.remove();
  for (const f of form.querySelectorAll('[aria-invalid]')) f.removeAttribute('aria-invalid');
  const top = form.querySelector('.form-error');
  if (top) top.textContent = '';
}

/** The element of ``form`` that stands for ``field``, or its nearest named parent ("contacts.0.x" -> "contacts"). */
function fieldElement(form, field) {
  const parts = field.replace(/^(query|path)\./, '').split('.');
  while (parts.length) {
    const found = form.querySelector(`[data-field="${CSS.escape(parts.join('.'))}"]`);
    if (found) return found;
    parts.pop();
  }
  return null;
}

/** Show ``message`` next to the element of ``field`` (or in the form's error line when no element names it). */
export function fieldError(form, field, message) {
  const target = field ? fieldElement(form, field) : null;
  if (!target) {
    const top = form.querySelector('.form-error');
    top.textContent = top.textContent ? `${top.textContent}; ${message}` : message;
    return;
  }
  const p = el('p', { class: 'field-error', role: 'alert', data: { errorFor: field } }, message);
  if (!target.id) target.id = `f-${Math.random().toString(36).slice(2)}`;
  p.id = `${target.id}-error`;
  target.setAttribute('aria-invalid', 'true');
  target.setAttribute('aria-describedby', p.id);
  (target.parentElement.tagName === 'LABEL' ? target.parentElement : target).after(p);
}

/** An ApiError shown in ``form``: each 422 detail next to its field, anything else in the error line. */
export function showApiError(form, err) {
  clearErrors(form);
  const details = err.details && err.details.length ? err.details : [{ field: '', message: err.message }];
  for (const d of details) fieldError(form, d.field === 'body' ? '' : d.field, d.message);
  const first = form.querySelector('[aria-invalid="true"]');
  if (first) first.focus();
}

/** A number field's value, or null when empty; NaN stays NaN for the caller to report. */
export function numberOf(input) {
  return input.value.trim() === '' ? null : Number(input.value);
}

/** A button that removes only when clicked twice within 5 s (the first click asks). */
export function twoStep(button, action) {
  button.addEventListener('click', () => {
    if (button.dataset.armed) {
      clearTimeout(Number(button.dataset.armed));
      delete button.dataset.armed;
      action();
      return;
    }
    const label = button.textContent;
    button.textContent = t('form.really');
    button.dataset.armed = String(setTimeout(() => {
      delete button.dataset.armed;
      button.textContent = label;
    }, 5000));
  });
}

/** A named location as people read it: its label in the page's language, else its name with spaces. */
export function placeName(name, location) {
  const labels = (location && location.labels) || {};
  return labels[lang()] || String(name).replaceAll('_', ' ');
}

/** ``box`` filled with one check box per name (``checked`` ticked; ``label(name)`` shown), or ``empty`` when none. */
export function fillCheckList(box, names, checked, empty, label = (n) => n) {
  box.replaceChildren(...(names.length ? names.map((n) => {
    const input = el('input', { type: 'checkbox', value: n });
    input.checked = checked.includes(n);
    const row = el('label', { class: 'toggle' });
    row.append(input, ` ${label(n)}`);
    return row;
  }) : [el('span', { class: 'muted' }, empty)]));
}

/** The values of the ticked check boxes in ``box``. */
export function checkedValues(box) {
  return [...box.querySelectorAll('input:checked')].map((b) => b.value);
}

/** A list row: the name, a muted line, then ``buttons`` ([label, aria-label, onClick, {cls, twoStep}]). */
export function listRow(id, name, meta, buttons, cls = 'form-row') {
  const li = el('li', { class: cls, data: { id } });
  li.append(el('span', { class: 'row-name' }, name), el('span', { class: 'row-meta muted' }, meta));
  for (const [label, aria, action, opts = {}] of buttons) {
    const b = el('button', { type: 'button', class: opts.cls || 'small', 'aria-label': aria }, label);
    if (opts.twoStep) twoStep(b, action);
    else b.addEventListener('click', () => action(b));
    li.append(b);
  }
  return li;
}

/** Submit ``form``: ``body()`` gives {body} or {local: [field, message]} (judged in the page); ``send(body)`` saves
 * it, and its ApiError is shown next to the fields it names. Resolves to what ``send`` returned, or null. */
export async function submitForm(form, body, send) {
  clearErrors(form);
  const { body: value, local } = body();
  if (local) {
    fieldError(form, ...local);
    return null;
  }
  try {
    return await send(value);
  } catch (err) {
    showApiError(form, err);
    return null;
  }
}
