// The one-decision screens: a prompt (icon, heading, text, big buttons, optional countdown) that reminders, the
// emergency dialogue, guiding and later services (transport, incoming call) all use; and the pairing keypad.

import { button, el, icon, t } from './ui.js';

// A prompt: { icon, tone, title, lines: [text], buttons: [{ label, cls, action }], countdown?: seconds }.
// tone colours the icon: 'alert' | 'calm' | 'ok'. Each screen has exactly one heading and one row of buttons.
export function prompt(spec) {
  const lines = (spec.lines || []).filter(Boolean).map((text) => el('p', { class: 'prompt-text' }, text));
  const buttons = el('div', { class: `choices choices-${spec.buttons.length}` },
    spec.buttons.map((b) => button([b.icon ? icon(b.icon, 'icon icon-btn') : null, b.label], b.cls, b.action,
      { 'data-action': b.name })));
  const count = spec.countdown === undefined ? null
    : el('p', { class: 'countdown', role: 'timer', 'aria-live': 'off', id: 'countdown' }, spec.countdown);
  return el('section', { class: `prompt tone-${spec.tone || 'calm'}`, 'aria-labelledby': 'prompt-title', 'data-screen': spec.screen },
    el('div', { class: 'prompt-head' },
      spec.icon ? el('div', { class: 'prompt-icon' }, icon(spec.icon, 'icon icon-large')) : null,
      el('h1', { id: 'prompt-title' }, spec.title)),
    el('div', { class: 'prompt-body' }, lines, count),
    buttons);
}

// A countdown shown in the prompt, counted locally from the server's seconds_left (never a limit of its own).
export class Countdown {
  constructor(node, seconds, format) {
    this.node = node;
    this.deadline = performance.now() + seconds * 1000;
    this.format = format;
    this.timer = setInterval(() => this.tick(), 250);
    this.tick();
  }

  left() {
    return Math.max(0, Math.ceil((this.deadline - performance.now()) / 1000));
  }

  tick() {
    this.node.textContent = this.format(this.left());
  }

  stop() {
    clearInterval(this.timer);
  }
}

// The pairing screen: six digits typed on a large keypad (or taken from the QR code's URL by the caller).
export function pairingScreen(onCode) {
  let digits = '';
  const shown = el('output', { class: 'pair-digits', 'aria-label': t('pair_digits'), id: 'pair-digits' }, '– – – – – –');
  const message = el('p', { class: 'pair-message', role: 'alert', id: 'pair-message' });
  const ok = button(t('pair_ok'), 'btn-go key-ok', () => digits.length === 6 && onCode(digits, message), {
    'data-key': 'ok', disabled: true,
  });
  const update = () => {
    shown.textContent = (digits + '______').slice(0, 6).split('').map((c) => (c === '_' ? '–' : c)).join(' ');
    ok.disabled = digits.length !== 6;
  };
  const keys = ['1', '2', '3', '4', '5', '6', '7', '8', '9'].map((d) => button(d, 'btn-key', () => {
    if (digits.length < 6) digits += d;
    update();
  }, { 'data-key': d }));
  const del = button(icon('back', 'icon icon-btn'), 'btn-key btn-quiet', () => {
    digits = digits.slice(0, -1);
    update();
  }, { 'aria-label': t('pair_delete'), 'data-key': 'del' });
  const zero = button('0', 'btn-key', () => {
    if (digits.length < 6) digits += '0';
    update();
  }, { 'data-key': '0' });
  return el('section', { class: 'pairing', 'aria-labelledby': 'pair-title', 'data-screen': 'pair' },
    el('div', { class: 'pair-info' },
      el('h1', { id: 'pair-title' }, t('pair_title')),
      el('p', {}, t('pair_text')),
      shown, message, ok),
    el('div', { class: 'keypad' }, keys, zero, del));
}
