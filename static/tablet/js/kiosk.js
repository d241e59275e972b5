// The resident's kiosk: pairing, then one screen at a time. What the robot says (an emergency dialogue, a
// reminder) comes over the WebSocket and goes in front of what the resident chose (home, a game, guiding);
// when it is over, the resident's screen comes back as they left it.

import { ApiError, Stream, api, keepToken, token, whenUnauthorized } from './api.js';
import { KioskCalls } from './calls.js';
import { AppFrame } from './appframe.js';
import { activitiesScreen, memoryGame, quizGame } from './games.js';
import { keepAwake, keepShell } from './device.js';
import { Countdown, pairingScreen, prompt } from './screens.js';
import { ANSWERABLE, serviceScreen, serviceSpeech } from './services.js';
import { button, el, icon, language, locale, place, setLanguage, setPlaceLabels, silence, speak, t } from './ui.js';

const $ = (id) => document.getElementById(id);
const HOME_REFRESH = 5000; // [ms]
const ACTIVE = new Set(['asking', 'confirming']);
const HELP_COMING = new Set(['help_called', 'staff_on_site']);
const CLOSED = new Set(['resolved', 'nobody_found', 'canceled']);
const KIND_ICON = { medication: 'medication', appointment: 'appointment', drink: 'drink', custom: 'custom' };
const ANSWERED_MS = 4000; // [ms] the confirmation after an answer ("Thank you") stays this long

const state = {
  home: null, // GET /tablet/home
  flow: null, // { key, node } the screen the resident chose
  emergency: null, // the open emergency the tablet shows
  helpPressed: false, // Help pressed, the emergency not known yet
  mine: null, // the emergency this tablet raised (Help): staff are alerted even when the robot finds nobody
  dismissed: null, // the emergency whose "Help is on the way" the resident put away
  reminder: null, // the reminders 'show' event on screen
  service: null, // the services 'prompt' event on screen (guide, transport, drinks round)
  answered: null, // { key, node }: the confirmation of the resident's answer, shown for ANSWERED_MS
  shownKey: null,
  countdown: null,
  stream: null,
  homeTimer: null,
  online: null, // the stream is up (null: not known yet)
  offlineSince: null, // [ms] when the link went (the banner says since when; what is shown may be stale)
};

// ---- boot and pairing ------------------------------------------------------------------------------------
function pairFromUrl() {
  const m = location.hash.match(/pair=(\d{6})/);
  history.replaceState(null, '', location.pathname);
  return m ? m[1] : null;
}

async function redeem(code, message) {
  try {
    const res = await api.redeem(code);
    keepToken(res.token);
    if (message) message.textContent = t('pair_done');
    start();
  } catch (err) {
    const text = err instanceof ApiError && err.status === 429 ? t('pair_wait', { seconds: err.retryAfter || 60 })
      : t('pair_wrong');
    if (message) message.textContent = text;
    else showPairing(text);
  }
}

function showPairing(text) {
  stop();
  setLanguage(document.documentElement.lang || 'de');
  $('bar').hidden = true;
  const node = pairingScreen((code, message) => redeem(code, message));
  $('screen').replaceChildren(node);
  if (text) $('pair-message').textContent = text;
  document.body.dataset.screen = 'pair';
}

function stop() {
  if (state.stream) state.stream.close();
  state.stream = null;
  clearInterval(state.homeTimer);
  if (state.countdown) state.countdown.stop();
  state.countdown = null;
}

async function start() {
  stop();
  state.flow = null;
  state.shownKey = null;
  await refreshHome();
  goHome();
  const topics = ['reminders', 'emergencies', 'events'];
  if (state.home?.services?.call) topics.push('calls');
  if (state.home?.services?.care_services) topics.push('services');
  state.stream = new Stream(topics, onMessage, linkChanged);
  state.calls = state.calls || new KioskCalls(state.stream);
  state.calls.stream = state.stream;
  state.stream.open();
  state.homeTimer = setInterval(refreshHome, HOME_REFRESH);
}

// ---- the link: a banner and greyed status while it is down ------------------------------------------------
function linkChanged(up) {
  if (up === state.online) return;
  state.online = up;
  if (!up && state.offlineSince === null) state.offlineSince = Date.now();
  if (up) state.offlineSince = null;
  document.body.classList.toggle('stale', !up);
  showLink();
  updateBar();
  if ($('home-status')) $('home-status').textContent = statusLine();
  if (up) {
    syncEmergencies();
    refreshHome();
    if (state.calls) state.calls.reconnected();
  }
}

function showLink() {
  const banner = $('offline');
  banner.hidden = state.online !== false;
  if (state.online !== false) return;
  const since = new Date(state.offlineSince).toLocaleTimeString(locale(), { hour: '2-digit', minute: '2-digit' });
  banner.textContent = t('offline_since', { time: since });
}

whenUnauthorized(() => {
  keepToken(null);
  showPairing();
});

// ---- what the server says --------------------------------------------------------------------------------
function onMessage(msg) {
  if (msg.type === 'reminders') onReminder(msg.data);
  else if (msg.type === 'emergencies') onEmergency(msg.data);
  else if (msg.type === 'services') onService(msg.data);
  else if (msg.type === 'calls' && state.calls) state.calls.onTopic(msg.data);
  else if (msg.type === 'call' && state.calls) state.calls.onSignal(msg);
  else if (msg.type === 'event' && msg.data && msg.data.kind === 'task' && state.flow && state.flow.task) {
    if (msg.data.task.id === state.flow.task) guidingUpdate(msg.data.task);
  }
}

function onReminder(ev) {
  if (ev.event === 'show') {
    state.reminder = ev;
    state.shownKey = null; // a re-ask shows (and says) it again
  } else if (ev.event === 'hide' && state.reminder && state.reminder.occurrence_id === ev.occurrence_id) {
    state.reminder = null;
  }
  render();
}

const SERVICE_MS = 30000; // [ms] a service's notice without a question (arrived, preempted) stays this long

function onService(ev) {
  if (ev.event !== 'prompt') return;
  if (state.flow && state.flow.task === ev.task && !ANSWERABLE.has(ev.screen) && ev.screen !== 'preempted') {
    speak(serviceSpeech(ev)); // the resident's own "Take me to…": its guiding screen (with Stop) stays
    return;
  }
  if (ev.screen === 'done') {
    if (state.service && state.service.task === ev.task) state.service = null;
  } else {
    state.service = ev;
    state.shownKey = null;
    speak(serviceSpeech(ev));
    if (!ANSWERABLE.has(ev.screen)) {
      setTimeout(() => { if (state.service === ev) dismissService(); }, SERVICE_MS);
    }
  }
  render();
}

function dismissService() {
  state.service = null;
  render();
}

async function answerService(taskId, what) {
  try {
    await api.answerService(taskId, what);
  } catch {
    // the question is over already (timed out, or staff answered): the next event says what happens
  }
  dismissService();
}

function helpComing(em) {
  return HELP_COMING.has(em.state) || (em.id === state.mine && em.state === 'nobody_found' && em.alert_id);
}

function onEmergency(em) {
  if (CLOSED.has(em.state) && !helpComing(em)) {
    if (state.emergency && state.emergency.id === em.id) state.emergency = null;
  } else {
    state.emergency = em;
  }
  render();
  refreshHome();
}

async function syncEmergencies() {
  try {
    const open = await api.emergencies();
    const list = Array.isArray(open) ? open : open.emergencies || [];
    state.emergency = list.find((e) => e.dialogue && ACTIVE.has(e.dialogue.state)) || list.find((e) => HELP_COMING.has(e.state)) || null;
    render();
  } catch {
    // no emergencies service (yet): nothing to show
  }
}

const LANG_KEY = 'mobika.tablet.language'; // the last language the robot asked for: a reload while it is down keeps it

function rememberLanguage(lang) {
  try {
    localStorage.setItem(LANG_KEY, lang);
  } catch {
    // storage disabled: German until the robot answers
  }
}

function rememberedLanguage() {
  try {
    return localStorage.getItem(LANG_KEY) || 'de';
  } catch {
    return 'de';
  }
}

async function refreshHome() {
  try {
    state.home = await api.home();
  } catch {
    return;
  }
  setPlaceLabels(state.home.place_labels);
  rememberLanguage(state.home.language);
  const lang = state.reminder?.resident?.language?.slice(0, 2) || state.home.language;
  if (lang !== language()) {
    setLanguage(lang);
    state.shownKey = null;
    showLink();
  }
  const home = state.flow && state.flow.key === 'home';
  if (!state.flow || (home && (state.flow.sig !== servicesSig() || state.flow.lang !== language()))) {
    state.shownKey = null;
    goHome(false); // a button appeared or went, or the language changed: build home again
  } else if (home) updateHome();
  updateBar();
  render();
}

// ---- choosing what is on screen ----------------------------------------------------------------------------
function urgent() {
  const em = state.emergency;
  if (em && em.dialogue && ACTIVE.has(em.dialogue.state)) return ['emergency', `${em.id}:${em.dialogue.question}`];
  if (em && helpComing(em) && em.id !== state.dismissed) return ['help_coming', `${em.id}:${em.state}`];
  const calling = em && em.id === state.mine && !CLOSED.has(em.state) && em.id !== state.dismissed;
  if (state.helpPressed || calling) return ['help_calling', em ? em.id : 'help'];
  if (state.answered) return ['answered', state.answered.key];
  if (state.reminder) return ['reminder', `${state.reminder.occurrence_id}:${state.reminder.ask}`];
  if (state.service) return ['service', `${state.service.task}:${state.service.screen}:${state.service.ask || 0}`];
  return null;
}

function render() {
  const u = urgent();
  const key = u ? u.join('|') : `flow|${state.flow ? state.flow.key : ''}`;
  if (key === state.shownKey) return;
  state.shownKey = key;
  if (state.countdown) state.countdown.stop();
  state.countdown = null;
  let node;
  if (!u) {
    silence();
    if (state.flow.key === 'home' && state.flow.lang !== language()) goHome(false); // the language changed
    node = state.flow.node;
  } else if (u[0] === 'emergency') node = emergencyScreen(state.emergency);
  else if (u[0] === 'help_coming') node = helpComingScreen(state.emergency);
  else if (u[0] === 'answered') node = state.answered.node;
  else if (u[0] === 'service') node = serviceScreen(state.service, answerService, dismissService);
  else if (u[0] === 'help_calling') node = prompt({
    screen: 'help_calling', icon: 'help', tone: 'alert', title: t('help_calling'), lines: [t('help_calling_text')],
    buttons: [],
  });
  else {
    node = reminderScreen(state.reminder);
    const { occurrence_id: id, ask } = state.reminder;
    api.seen(id, ask).catch(() => {}); // on screen: only now does it count as shown (a late ack is refused)
  }
  const screenName = node.dataset.screen;
  document.body.dataset.screen = screenName;
  $('bar').hidden = ['home', 'emergency', 'help_calling', 'help_coming', 'answered'].includes(screenName);
  $('bar-home').hidden = !!u;
  $('screen').replaceChildren(node);
  const heading = node.querySelector('h1');
  if (heading) heading.setAttribute('tabindex', '-1');
  updateBar();
}

function setFlow(key, node, extra = {}, show = true) {
  if (state.flow && state.flow.frame && state.flow.node !== node) state.flow.frame.close(); // the app's stream too
  state.flow = { key, node, lang: language(), ...extra };
  if (show) render();
}

function updateBar() {
  $('bar-home').replaceChildren(icon('back', 'icon icon-btn'), t('home'));
  $('bar-help').replaceChildren(icon('help', 'icon icon-btn'), t('help'));
  $('bar-status').textContent = statusLine();
}

$('bar-home').addEventListener('click', () => {
  if (state.flow && state.flow.task) stopGuiding();
  goHome();
});
$('bar-help').addEventListener('click', () => pressHelp());

// ---- home ----------------------------------------------------------------------------------------------------
function fmtTime(iso) {
  const tz = state.home?.resident?.timezone;
  return new Date(iso).toLocaleTimeString(locale(), { hour: '2-digit', minute: '2-digit', timeZone: tz || undefined });
}

function statusLine() {
  const h = state.home;
  if (state.online === false) return h ? `${t('stale')} · ${liveLine(h)}` : t('stale');
  if (!h) return '';
  return liveLine(h);
}

function liveLine(h) {
  if (state.emergency && helpComing(state.emergency)) return t('doing_help');
  const d = h.doing || { state: 'idle' };
  let doing;
  if (d.state === 'on_my_way') doing = d.to ? t('doing_on_my_way_to', { name: d.to }) : t('doing_on_my_way');
  else if (d.state === 'driving') doing = d.to ? t('doing_driving', { place: place(d.to) }) : t('doing_driving_somewhere');
  else doing = t(`doing_${d.state}`);
  const b = h.battery;
  if (!b) return doing;
  const key = b.charging ? 'battery_charging' : b.low ? 'battery_low' : 'battery';
  return `${doing} · ${t(key, { percent: b.percent })}`;
}

function homeScreen() {
  const h = state.home || { services: {}, destinations: [] };
  const s = h.services || {};
  const big = (name, cls, action, show = true) => (show
    ? button([icon(name, 'icon icon-btn'), el('span', { class: 'btn-label' }, t(name))], cls, action, { 'data-action': name })
    : null);
  const buttons = [
    big('help', 'btn-help btn-home', () => pressHelp()),
    big('call', 'btn-calm btn-home', () => openCall(), !!s.call),
    big('activities', 'btn-calm btn-home', () => openActivities()),
    big('take_me', 'btn-calm btn-home', () => openTakeMe(), !!s.take_me), // unknown (no robot yet): hidden
  ].filter(Boolean);
  return el('section', { class: 'home', 'aria-labelledby': 'clock', 'data-screen': 'home' },
    el('div', { class: 'home-info' },
      el('h1', { class: 'clock', id: 'clock' }),
      el('p', { class: 'date', id: 'date' }),
      el('p', { class: 'greeting', id: 'greeting' }),
      el('p', { class: 'next', id: 'next' }),
      el('p', { class: 'home-status', id: 'home-status', role: 'status' })),
    el('div', { class: `home-buttons home-buttons-${buttons.length}` }, buttons));
}

function tick() {
  const clock = $('clock');
  if (!clock) return;
  const tz = state.home?.resident?.timezone;
  const now = new Date();
  clock.textContent = now.toLocaleTimeString(locale(), { hour: '2-digit', minute: '2-digit', timeZone: tz || undefined });
  $('date').textContent = now.toLocaleDateString(locale(), {
    weekday: 'long', day: 'numeric', month: 'long', year: 'numeric', timeZone: tz || undefined,
  });
}
setInterval(tick, 1000);

function updateHome() {
  if (!$('greeting')) return;
  const h = state.home || {};
  $('greeting').textContent = h.resident ? t('hello', { name: addressOf(h.resident) }) : t('hello_anyone');
  const next = h.next_appointment;
  $('next').textContent = next ? t('next_appointment', { title: next.title, time: fmtTime(next.due) })
    : h.resident ? t('no_appointment') : '';
  $('home-status').textContent = statusLine();
  tick();
}

function servicesSig() {
  return JSON.stringify([state.home?.services || {}, state.home?.destinations || []]);
}

function goHome(show = true) {
  setFlow('home', homeScreen(), { sig: servicesSig() }, show);
  updateHome();
}

// ---- help and the emergency dialogue ------------------------------------------------------------------------
function helpOffline() {
  speak(`${t('help_offline_title')}. ${t('help_offline_text')}`);
  setFlow('help_offline', prompt({
    screen: 'help_offline', icon: 'help', tone: 'alert', title: t('help_offline_title'),
    lines: [t('help_offline_text'), t('help_offline_wait')],
    buttons: [{ name: 'home', label: t('home'), cls: 'btn-quiet', icon: 'back', action: () => goHome() }],
  }));
}

async function pressHelp() {
  if (state.online === false) {
    helpOffline(); // nothing can reach the robot: say what to do instead
    return;
  }
  state.helpPressed = true;
  render();
  speak(t('help_calling'));
  try {
    const em = await api.help();
    state.mine = em.id;
    const now = await api.emergency(em.id).catch(() => em); // it may have moved on while the answer came
    // Help pressed holds its screen until the emergency is known to be this tablet's: the stream's events for it
    // may come first (they cleared it, and the flow under it, an app's frame, came back for a moment)
    state.helpPressed = false;
    onEmergency(now);

  } catch (err) {
    state.helpPressed = false;
    render();
    if (err instanceof ApiError && err.status === 0) {
      helpOffline();
      return;
    }
    setFlow('help_failed', prompt({
      screen: 'help_failed', icon: 'help', tone: 'alert', title: t('help'), lines: [t('help_failed')],
      buttons: [{ name: 'help', label: t('help'), cls: 'btn-help', icon: 'help', action: () => pressHelp() }],
    }));
  }
}

function emergencyScreen(em) {
  const d = em.dialogue;
  const confirming = d.question === 'confirm_no';
  const answer = (value) => async () => {
    try {
      onEmergency(await api.answerEmergency(em.id, value));
    } catch {
      syncEmergencies();
    }
  };
  const buttons = confirming
    ? [{ name: 'yes', label: t('fine'), cls: 'btn-go', icon: 'ok', action: answer('yes') },
      { name: 'no', label: t('get_help'), cls: 'btn-help', icon: 'help', action: answer('no') }]
    : [{ name: 'yes', label: t('yes'), cls: 'btn-help', icon: 'help', action: answer('yes') },
      { name: 'no', label: t('no'), cls: 'btn-calm', action: answer('no') }];
  const node = prompt({
    screen: 'emergency', icon: 'help', tone: 'alert', title: t(confirming ? 'confirm_no' : 'need_help'),
    buttons, countdown: '',
  });
  const seconds = Math.max(0, Number(d.seconds_left ?? 0));
  state.countdown = new Countdown(node.querySelector('.countdown'), seconds, (s) => t('countdown', { seconds: s }));
  speak(t(confirming ? 'confirm_speech' : 'countdown_speech'));
  return node;
}

function helpComingScreen(em) {
  const fine = em.dialogue && em.dialogue.question === 'confirm_no' && em.dialogue.answer === 'yes';
  speak(fine ? `${t('fine_title')}. ${t('fine_text')}` : t('help_on_way_speech'));
  return prompt({
    screen: 'help_coming', icon: 'ok', tone: 'ok', title: fine ? t('fine_title') : t('help_on_way'),
    lines: [em.state === 'staff_on_site' ? t('staff_here') : fine ? t('fine_text') : t('help_on_way_text')],
    buttons: [{ name: 'home', label: t('home'), cls: 'btn-quiet', icon: 'back', action: () => {
      state.dismissed = em.id;
      render();
    } }],
  });
}

// ---- reminders ----------------------------------------------------------------------------------------------
/** How the resident is addressed: the form of address staff gave ("Frau Schmidt"), else the name. */
function addressOf(resident) {
  return (resident && (resident.form_of_address || resident.name)) || '';
}

/** What the robot says after an answer: thanks, when it asks again, or that it tells the nurse. */
function answeredText(action, occ) {
  if (action === 'confirm') return t('answered_thanks');
  if (action === 'snooze' && occ && occ.ask_again_at) {
    const zone = state.home?.resident?.timezone;
    const time = new Date(occ.ask_again_at).toLocaleTimeString(locale(), {
      hour: '2-digit', minute: '2-digit', hourCycle: 'h23', ...(zone ? { timeZone: zone } : {}) });
    return t('answered_later', { time });
  }
  if (action === 'decline' && occ && occ.alert_id) return t('answered_nurse');
  return t('answered_ok');
}

function showAnswered(action, occ) {
  const text = answeredText(action, occ);
  speak(text);
  const key = `${action}:${Date.now()}`;
  state.answered = { key, node: prompt({ screen: 'answered', icon: 'ok', tone: 'ok', title: text, buttons: [] }) };
  setTimeout(() => {
    if (state.answered && state.answered.key === key) state.answered = null;
    render();
  }, ANSWERED_MS);
}

function reminderScreen(ev) {
  const who = addressOf(ev.resident);
  const lang = ev.resident?.language?.slice(0, 2);
  if (lang && lang !== language()) setLanguage(lang);
  const answer = (action) => async () => {
    let occ = null;
    try {
      occ = await api.answerReminder(ev.occurrence_id, action);
    } catch {
      // already answered elsewhere: the hide event brings the resident back
    }
    if (state.reminder && state.reminder.occurrence_id === ev.occurrence_id) state.reminder = null;
    if (occ) showAnswered(action, occ);
    render();
  };
  const noLabel = ev.kind === 'medication' ? t('no_medication') : t('no');
  const buttons = ev.needs_confirmation
    ? [{ name: 'done', label: t('done'), cls: 'btn-go', icon: 'ok', action: answer('confirm') },
      { name: 'later', label: t('later'), cls: 'btn-calm', action: answer('snooze') },
      { name: 'no', label: noLabel, cls: 'btn-quiet', action: answer('decline') }]
    : [{ name: 'done', label: t('done'), cls: 'btn-go', icon: 'ok', action: () => { state.reminder = null; render(); } }];
  speak(t('reminder_speech', { name: who, title: ev.title, text: ev.text || '' }));
  return prompt({
    screen: 'reminder', icon: KIND_ICON[ev.kind] || 'custom', tone: 'calm',
    title: ev.title,
    lines: [t(`kind_${ev.kind}`), ev.text, ev.resident?.name ? t('for_whom', { name: ev.resident.name }) : null],
    buttons,
  });
}

// ---- activities ---------------------------------------------------------------------------------------------
function openActivities() {
  const chosen = (name, app) => (name === 'app' ? openApp(app) : name === 'memory' ? playMemory() : playQuiz());
  setFlow('activities', activitiesScreen(chosen, state.home?.apps || [], language()));
}

// an app's page: the frame stays in state.flow while Help, a reminder or the emergency dialogue is in front
function openApp(app) {
  const frame = new AppFrame(app, language());
  setFlow(`app:${app.id}`, frame.node, { frame });
}

function playMemory() {
  setFlow('memory', memoryGame(finished));
}

function playQuiz() {
  setFlow('quiz', quizGame(finished));
}

async function finished(result) {
  const body = { ...result, duration: Math.round(result.duration * 10) / 10 };
  if (state.home?.resident) body.resident_id = state.home.resident.id;
  let saved = '';
  try {
    await api.activity(body);
    saved = t('saved');
  } catch {
    saved = '';
  }
  const text = result.activity === 'memory' ? t('memory_result', { total: result.max_score, moves: result.moves })
    : t('quiz_result', { score: result.score, total: result.max_score });
  speak(text);
  setFlow('result', prompt({
    screen: 'result', icon: 'ok', tone: 'ok', title: t(result.activity), lines: [text, saved],
    buttons: [
      { name: 'again', label: t('play_again'), cls: 'btn-calm', action: result.activity === 'memory' ? playMemory : playQuiz },
      { name: 'home', label: t('home'), cls: 'btn-go', action: goHome },
    ],
  }));
}

// ---- take me to… (a navigate task; the robot drives, the resident follows) ------------------------------------
function openTakeMe() {
  const places = (state.home?.destinations || []).map((name) => button(place(name), 'btn-calm btn-place', () => guide(name), {
    'data-place': name,
  }));
  setFlow('take_me', el('section', { class: 'menu', 'aria-labelledby': 'menu-title', 'data-screen': 'take_me' },
    el('h1', { id: 'menu-title' }, t('take_me_title')),
    el('div', { class: `choices choices-${Math.min(places.length, 3)}` }, places)));
}

async function openCall() {
  const resident = state.home?.resident?.id;
  let contacts = [{ to: 'staff', name: t('call_nurse') }];
  try {
    contacts = (await state.calls.contacts(resident)).map((c) => (c.to === 'staff' ? { ...c, name: t('call_nurse') } : c));
  } catch {
    // offline: the nurse only, whose call fails visibly if the link is down
  }
  // each with the contact's photo, or their initial in a circle (the nurse: the initial)
  const choices = contacts.map((c) => button([state.calls.avatar(c, 'call-avatar-list'), el('span', {}, c.name)],
    'btn-calm btn-place btn-contact', () => state.calls.place(c, resident).catch(() => goHome()),
    { 'data-contact': c.link || 'staff' }));
  setFlow('call', el('section', { class: 'menu', 'aria-labelledby': 'menu-title', 'data-screen': 'call' },
    el('h1', { id: 'menu-title' }, t('call_whom')),
    el('div', { class: `choices choices-${Math.min(choices.length, 3)}` }, choices)));
}

async function guide(name) {
  let task;
  try {
    task = await api.guide(name);
  } catch {
    guideEnded(name, false);
    return;
  }
  speak(`${t('guiding')}. ${t('guiding_to', { place: place(name) })}`);
  setFlow(`guiding:${task.id}`, prompt({
    screen: 'guiding', icon: 'take_me', tone: 'calm', title: t('guiding'),
    lines: [t('guiding_to', { place: place(name) }), t('guiding_text')],
    buttons: [{ name: 'stop', label: t('stop'), cls: 'btn-calm', action: () => stopGuiding() }],
  }), { task: task.id, place: name });
  refreshHome(); // the bar says where the robot is going
}

function guidingUpdate(task) {
  if (['succeeded', 'failed', 'canceled'].includes(task.state)) guideEnded(state.flow.place, task.state === 'succeeded');
}

async function stopGuiding() {
  const id = state.flow && state.flow.task;
  if (!id) return;
  state.flow.task = null;
  try {
    await api.cancelTask(id);
  } catch {
    // it ended already
  }
  goHome();
}

function guideEnded(name, ok) {
  const text = ok ? t('arrived', { place: place(name) }) : t('not_there', { place: place(name) });
  speak(text);
  setFlow('guided', prompt({
    screen: 'guided', icon: ok ? 'ok' : 'take_me', tone: ok ? 'ok' : 'calm', title: text,
    buttons: [{ name: 'home', label: t('home'), cls: 'btn-go', action: goHome }],
  }));
}

// ---- go ----------------------------------------------------------------------------------------------------
keepShell();
keepAwake();
setLanguage(rememberedLanguage());
const code = pairFromUrl();
if (code) redeem(code, null);
else if (token()) start();
else showPairing();
