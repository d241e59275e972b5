// The caller's page (/call/#token=…): a guest link's token, its PIN if it has one, then a video call with the
// robot's tablet; drive buttons (on an unordered, no-retransmit data channel to the kiosk, the WebSocket as a
// fallback) and the link's allowed places; the connection's quality from getStats.

import { GuestMap } from './guestmap.js';
import { endText, reasonText } from './reasons.js';
import { CallPeer, quality } from './rtc.js';
import de from '../i18n/de.js';
import en from '../i18n/en.js';

const $ = (id) => document.getElementById(id);
const strings = (navigator.language || 'en').toLowerCase().startsWith('de') ? de : en;
const t = (key, vars = {}) => (strings[key] || key).replace(/\{(\w+)\}/g, (_, k) => vars[k] ?? '');
t.has = (key) => key in strings;
const DRIVE = { forward: [0.25, 0], back: [-0.15, 0], left: [0, 0.6], right: [0, -0.6] };
const RESEND = 100; // [ms] while a drive button is held (the robot stops 0.5 s after the last command)
const FINAL = new Set(['declined', 'missed', 'ended', 'failed']);
const LONGEST_TIMER = 2 ** 31 - 1; // [ms] setTimeout's limit

const token = (location.hash.match(/token=([\w-]+)/) || [])[1] || sessionStorage.getItem('mobika.guest');
if (token) sessionStorage.setItem('mobika.guest', token);
history.replaceState(null, '', location.pathname);

const state = { link: null, ws: null, call: null, peer: null, joinSent: false, media: null, channel: null, seq: 0,
  timer: null };
window.mobikaCall = { // for people debugging (and the browser test): the call, and the socket dropped as by the Wi-Fi
  stats: null, state: null, via: null, dropSocket: () => state.ws && state.ws.close() };

async function fetchBlob(path) {
  const res = await fetch(path, { headers: { Authorization: `Bearer ${token}` }, cache: 'no-store' });
  if (!res.ok) throw new Error(String(res.status));
  return res.blob();
}

async function request(method, path, body) {
  const init = { method, headers: { Authorization: `Bearer ${token}` }, cache: 'no-store' };
  if (body !== undefined) {
    init.headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(body);
  }
  const res = await fetch(`/api/v1${path}`, init);
  const data = await res.json().catch(() => ({}));
  if (!res.ok) {
    const error = data.error || {};
    throw Object.assign(new Error(error.message || res.status), { status: res.status, reason: error.reason });
  }
  return data;
}

function say(key, vars) {
  $('status').textContent = t(key, vars);
}

/** A moment (ISO) as the page shows it: weekday, date and 24 h time in the link's zone (else the browser's). */
function localTime(iso, zone = state.link && state.link.hours ? state.link.hours.timezone : undefined) {
  return new Date(iso).toLocaleString(strings === de ? 'de-DE' : 'en-GB', {
    weekday: 'long', day: 'numeric', month: 'long', hour: '2-digit', minute: '2-digit', hourCycle: 'h23',
    timeZone: zone });
}

/** Why the server refused, in the page's language (never its English message). */
function refused(err) {
  $('status').textContent = reasonText(err, t, localTime);
}

async function boot() {
  document.documentElement.lang = strings === de ? 'de' : 'en';
  $('title').textContent = t('title');
  for (const [id, key] of [['call', 'call'], ['pin-label', 'pin'], ['hangup', 'hang_up'], ['unmute', 'unmute'],
    ['accept', 'accept'], ['decline', 'decline'], ['drive-title', 'drive'], ['places-title', 'places']]) {
    $(id).textContent = t(key);
  }
  for (const b of document.querySelectorAll('[data-drive]')) b.textContent = t(b.dataset.drive);
  if (!token) return say('reason_unknown');
  try {
    state.link = await request('GET', '/guest');
  } catch (err) {
    return refused(err);
  }
  $('who').textContent = `${t('guest', { name: state.link.name })} ${t('valid_until', {
    time: localTime(state.link.valid_until) })}`;
  $('pin').hidden = $('pin-label').hidden = !state.link.pin;
  $('start').hidden = false;
  showHours();
  $('start').addEventListener('submit', (ev) => { ev.preventDefault(); placeCall(); });
  $('hangup').addEventListener('click', () => hangUp());
  $('unmute').addEventListener('click', () => { $('remote').muted = false; $('unmute').hidden = true; });
  $('accept').addEventListener('click', () => answer(true));
  $('decline').addEventListener('click', () => answer(false));
  wireDrive();
  await openSocket();
}

/** When the link's visiting hours are: now (until when), or when the next window opens; Call waits for it. */
function showHours() {
  const link = state.link;
  const open = link.open_now;
  $('call').disabled = !open;
  window.mobikaCall.open = open;
  if (!link.hours && open) {
    $('hours').hidden = true;
    return;
  }
  const zone = link.hours ? link.hours.timezone : undefined;
  const at = (iso) => localTime(iso, zone);
  const local = Intl.DateTimeFormat().resolvedOptions().timeZone;
  const where = zone && zone !== local ? ` (${zone})` : '';
  let text = t('hours_none');
  if (open) text = t('hours_open', { time: at(link.open_until) + where });
  else if (link.next_open) text = t('hours_next', { time: at(link.next_open) + where });
  $('hours').textContent = text;
  $('hours').hidden = false;
  const next = open ? link.open_until : link.next_open;
  if (next) {
    const wait = Math.min(LONGEST_TIMER, Math.max(1000, new Date(next).getTime() - Date.now() + 1000));
    clearTimeout(state.hoursTimer);
    state.hoursTimer = setTimeout(reloadLink, wait);
  }
}

async function reloadLink() {
  try {
    state.link = await request('GET', '/guest');
    showHours();
  } catch (err) {
    refused(err);
  }
}

async function openSocket() {
  const { ticket } = await request('POST', '/auth/ws-ticket');
  const scheme = location.protocol === 'https:' ? 'wss' : 'ws';
  const ws = new WebSocket(`${scheme}://${location.host}/api/v1/ws?ticket=${encodeURIComponent(ticket)}`);
  state.ws = ws;
  ws.addEventListener('open', () => {
    send({ op: 'ping' });
    // answered with the state of each call of this link going on, and of the page's own call (it may have ended)
    send({ op: 'call', kind: 'listen', ...(state.call ? { call: state.call.id } : {}) });
    if (state.joinSent && state.call && !FINAL.has(state.call.state)) signal('join'); // the socket dropped
    state.beat = setInterval(() => send({ op: 'ping' }), 3000);
  });
  ws.addEventListener('message', (ev) => onMessage(JSON.parse(ev.data)));
  ws.addEventListener('close', () => {
    clearInterval(state.beat);
    setTimeout(() => openSocket().catch(() => {}), 2000);
  });
}

function send(obj) {
  if (state.ws && state.ws.readyState === WebSocket.OPEN) state.ws.send(JSON.stringify(obj));
}

function signal(kind, payload = {}) {
  send({ op: 'call', kind, call: state.call.id, ...payload });
}

async function placeCall() {
  try {
    await media();
    const pin = $('pin').value || undefined;
    state.call = await request('POST', '/calls', pin ? { pin } : {});
    $('start').hidden = true;
    say('waiting');
  } catch (err) {
    if (!(err instanceof DOMException)) refused(err); // a DOMException: the camera was refused, media() said so
  }
}

async function media() {
  if (!state.media) {
    try {
      state.media = await navigator.mediaDevices.getUserMedia({ video: true, audio: true });
    } catch (err) {
      say('no_camera');
      throw err;
    }
    $('local').srcObject = state.media;
  }
  return state.media;
}

async function answer(yes) {
  $('incoming').hidden = true;
  if (yes) await media();
  await request('POST', `/calls/${state.call.id}/${yes ? 'accept' : 'decline'}`)
    .catch(refused);
}

function onMessage(msg) {
  if (msg.type === 'ping') return send({ op: 'pong' });
  if (msg.type !== 'call') return;
  if (msg.event === 'state') return onState(msg.call);
  if (msg.event === 'joined' && msg.peer && state.peer) state.peer.resync(); // we joined again
  else if (msg.event === 'joined' && msg.peer) connect(msg);
  else if (msg.event === 'joined') state.joined = msg;
  else if (msg.event === 'peer_joined' && state.peer) state.peer.resync(); // the kiosk joined again
  else if (msg.event === 'peer_joined' && state.joined) connect(state.joined);
  else if (['offer', 'answer', 'ice'].includes(msg.event) && state.peer) state.peer.receive(msg);
  else if (msg.event === 'bye' && msg.code && t.has(`reason_ended_${msg.code}`)) say(`reason_ended_${msg.code}`);
  else if (msg.event === 'error' && msg.reason) refused({ reason: msg.reason, status: 409 });
  else if (msg.event === 'error') console.warn('call', msg.message);
}

function onState(call) {
  if (state.call && call.id !== state.call.id && !FINAL.has(state.call.state)) return;
  state.call = call;
  window.mobikaCall.state = call.state;
  if (call.state === 'ringing' && call.callee === 'remote') {
    $('incoming-text').textContent = t('incoming', { name: 'MobiKa' });
    $('incoming').hidden = false;
  } else if (call.state === 'accepted') {
    say('connecting');
    media().then(() => {
      state.joinSent = true;
      signal('join');
    });
  } else if (call.state === 'connected') say('connected');
  else if (call.state === 'reconnecting') say('reconnecting');
  else if (FINAL.has(call.state)) end(call);
}

function connect(joined) {
  state.joined = null;
  if (state.peer) return;
  state.peer = new CallPeer({
    signal, polite: joined.polite, iceServers: joined.ice_servers, media: state.media,
    onTrack: (stream) => { $('remote').srcObject = stream; },
    onState: (s) => signal('peer', { state: s }),
    onChannel: () => {},
  });
  state.channel = state.peer.driveChannel();
  $('live').hidden = false;
  $('drive').hidden = !state.call.permissions.drive;
  showPlaces();
  state.timer = setInterval(showStats, 1000);
}

function go(name) {
  request('POST', '/guest/go', { location: name }).catch(refused);
}

/** The allowed places as buttons on the map (where they are), or in a row when there is no map. */
async function showPlaces() {
  const places = state.link.locations || {};
  const names = Object.keys(places);
  $('places').hidden = !names.length;
  if (!names.length) return;
  if (!state.map) {
    state.map = new GuestMap({ request, fetchBlob, root: $('map'), onGo: go,
      label: { map: t('map'), robot: t('map_robot') } });
  }
  const onMap = await state.map.load(places);
  $('place-buttons').replaceChildren(...(onMap ? [] : names.map((name) => {
    const b = document.createElement('button');
    b.type = 'button';
    b.className = 'btn';
    b.textContent = name.replace(/_/g, ' ');
    b.addEventListener('click', () => go(name));
    return b;
  })));
  if (onMap && state.peer) state.map.start();
}

async function showStats() {
  if (!state.peer) return;
  const s = await state.peer.stats();
  window.mobikaCall.stats = s;
  $('quality').textContent = t('quality', { quality: t(`quality_${quality(s)}`) });
}

function wireDrive() {
  let held = null;
  const stopHeld = () => { clearInterval(held); held = null; };
  for (const b of document.querySelectorAll('[data-drive]')) {
    const [linear, angular] = DRIVE[b.dataset.drive];
    b.addEventListener('pointerdown', () => {
      stopHeld();
      drive(linear, angular);
      held = setInterval(() => drive(linear, angular), RESEND);
    });
    for (const ev of ['pointerup', 'pointerleave', 'pointercancel']) b.addEventListener(ev, stopHeld);
  }
  window.mobikaCall.drive = drive; // one command, as a held button sends it every 100 ms (via 'ws': the fallback)
  window.addEventListener('blur', stopHeld);
}

function drive(linear, angular, via = null) {
  if (!state.call || state.call.state !== 'connected') return;
  const cmd = { linear, angular, seq: state.seq++, sent: Date.now() };
  if (via !== 'ws' && state.channel && state.channel.readyState === 'open') {
    state.channel.send(JSON.stringify(cmd));
    window.mobikaCall.via = 'datachannel';
  } else {
    signal('drive', { ...cmd, via: 'ws' });
    window.mobikaCall.via = 'ws';
  }
}

async function hangUp() {
  if (state.call && !FINAL.has(state.call.state)) {
    await request('POST', `/calls/${state.call.id}/hangup`).catch(() => {});
  }
}

function end(call) {
  clearInterval(state.timer);
  if (state.map) state.map.stop();
  if (state.peer) state.peer.close();
  state.peer = null;
  state.joinSent = false;
  state.channel = null;
  $('live').hidden = true;
  $('status').textContent = endText(call, t) || t(call.state);
  $('start').hidden = false;
}

boot();
