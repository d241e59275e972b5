// Activation games with large targets and no time pressure: memory (six pairs) and a quiz (five questions).
// Each ends by calling done({activity, score, max_score, duration, moves?}); the kiosk stores it.

import { SYMBOLS, button, el, icon, raw, symbol, t } from './ui.js';

function shuffle(list) {
  const a = [...list];
  for (let i = a.length - 1; i > 0; i -= 1) {
    const j = Math.floor(Math.random() * (i + 1));
    [a[i], a[j]] = [a[j], a[i]];
  }
  return a;
}

// The games and the apps' pages (GET /tablet/home's apps: {id, name, url, title: {de, en}, icon}); an app's
// tile shows its title in the kiosk's language and its picture (a data: URI) or the activities icon.
export function activitiesScreen(open, apps = [], lang = 'de') {
  const choice = (name, text) => button(
    [icon(name, 'icon icon-btn'), el('span', { class: 'btn-label' }, t(name)), el('span', { class: 'btn-sub' }, text)],
    'btn-choice', () => open(name), { 'data-action': name },
  );
  const tile = (app) => button(
    [app.icon ? el('img', { class: 'icon icon-btn app-icon', src: app.icon, alt: '' })
      : icon('activities', 'icon icon-btn'),
      el('span', { class: 'btn-label' }, app.title[lang] || app.title.en || app.name),
      el('span', { class: 'btn-sub' }, t('app_by', { name: app.name }))],
    'btn-choice', () => open('app', app), { 'data-action': 'app', 'data-app': app.id },
  );
  const all = [choice('memory', t('memory_text')), choice('quiz', t('quiz_text')), ...apps.map(tile)];
  return el('section', { class: 'menu', 'aria-labelledby': 'menu-title', 'data-screen': 'activities' },
    el('h1', { id: 'menu-title' }, t('activities_title')),
    el('div', { class: `choices choices-${Math.min(all.length, 4)}` }, all));
}

export function memoryGame(done, pairs = 6) {
  const deck = shuffle([...SYMBOLS.slice(0, pairs), ...SYMBOLS.slice(0, pairs)]);
  const names = raw('symbols');
  const state = { open: [], found: 0, moves: 0, t0: null, busy: false };
  const counter = el('p', { class: 'game-status', role: 'status', id: 'memory-status' },
    t('memory_found', { found: 0, total: pairs }));
  const cards = deck.map((sym, i) => {
    const face = el('span', { class: 'card-face' }, symbol(sym));
    const card = button(face, 'card', () => turn(i), { 'aria-label': t('card_hidden', { n: i + 1 }), 'data-symbol': sym });
    return card;
  });
  const label = (i, key) => t(key, { n: i + 1, symbol: names[deck[i]] });

  function turn(i) {
    const card = cards[i];
    if (state.busy || card.classList.contains('card-up') || card.classList.contains('card-done')) return;
    if (state.t0 === null) state.t0 = performance.now();
    card.classList.add('card-up');
    card.setAttribute('aria-label', label(i, 'card_shown'));
    state.open.push(i);
    if (state.open.length < 2) return;
    state.moves += 1;
    const [a, b] = state.open;
    state.open = [];
    if (deck[a] === deck[b]) {
      for (const j of [a, b]) {
        cards[j].classList.replace('card-up', 'card-done');
        cards[j].setAttribute('aria-label', label(j, 'card_done'));
      }
      state.found += 1;
      counter.textContent = t('memory_found', { found: state.found, total: pairs });
      if (state.found === pairs) {
        const duration = (performance.now() - state.t0) / 1000;
        done({ activity: 'memory', score: pairs, max_score: pairs, moves: state.moves, duration });
      }
      return;
    }
    state.busy = true; // both stay face up long enough to remember, then turn back: no pressure on the player
    setTimeout(() => {
      for (const j of [a, b]) {
        cards[j].classList.remove('card-up');
        cards[j].setAttribute('aria-label', label(j, 'card_hidden'));
      }
      state.busy = false;
    }, 1600);
  }

  return el('section', { class: 'game', 'aria-labelledby': 'memory-title', 'data-screen': 'memory' },
    el('div', { class: 'game-head' }, el('h1', { id: 'memory-title' }, t('memory_title')), counter),
    el('div', { class: 'board', id: 'board' }, cards));
}

export function quizGame(done, count = 5) {
  const items = shuffle(raw('quiz_items')).slice(0, count);
  const state = { n: 0, score: 0, t0: performance.now() };
  const root = el('section', { class: 'game quiz', 'aria-labelledby': 'quiz-title', 'data-screen': 'quiz' });

  function ask() {
    const item = items[state.n];
    const feedback = el('p', { class: 'quiz-feedback', role: 'status', id: 'quiz-feedback' });
    const answers = shuffle(item.a).map((text) => button(text, 'btn-answer', () => choose(text), { 'data-answer': text }));
    const next = button(t('next'), 'btn-go', () => {
      state.n += 1;
      if (state.n < items.length) ask();
      else done({ activity: 'quiz', score: state.score, max_score: items.length, duration: (performance.now() - state.t0) / 1000 });
    }, { hidden: true, 'data-action': 'next' });

    function choose(text) {
      const right = text === item.a[0];
      if (right) state.score += 1;
      for (const b of answers) {
        b.disabled = true;
        if (b.dataset.answer === item.a[0]) b.classList.add('btn-right');
        else if (b.dataset.answer === text) b.classList.add('btn-wrong');
      }
      feedback.textContent = right ? t('quiz_right') : t('quiz_wrong', { answer: item.a[0] });
      next.hidden = false;
      next.focus();
    }

    root.replaceChildren(
      el('p', { class: 'quiz-count' }, t('quiz_question', { n: state.n + 1, total: items.length })),
      el('h1', { id: 'quiz-title', class: 'quiz-q' }, item.q),
      el('div', { class: 'answers' }, answers),
      el('div', { class: 'quiz-foot' }, feedback, next),
    );
  }

  ask();
  return root;
}
