// The kiosk's link to the robot: REST calls with the tablet token kept in localStorage, and the WebSocket
// (one-shot ticket, topics reminders/emergencies/events), heartbeating and reconnecting on its own.

const BASE = '/api/v1';
const KEY = 'mobika.tablet.token'; // not the dashboard's key: a staff browser may hold both

export class ApiError extends Error {
  constructor(status, code, message, retryAfter = 0) {
    super(message);
    this.status = status;
    this.code = code;
    this.retryAfter = retryAfter;
  }
}

export function token() {
  try {
    return localStorage.getItem(KEY);
  } catch {
    return null;
  }
}

export function keepToken(value) {
  try {
    if (value) localStorage.setItem(KEY, value);
    else localStorage.removeItem(KEY);
  } catch {
    // storage disabled: paired until the page is closed
  }
  memory = value;
}

let memory = null;
let onUnauthorized = () => {};

export function whenUnauthorized(fn) {
  onUnauthorized = fn;
}

export async function request(method, path, body, { auth = true } = {}) {
  const headers = {};
  const tok = token() || memory;
  if (auth && tok) headers.Authorization = `Bearer ${tok}`;
  const init = { method, headers, cache: 'no-store' };
  if (body !== undefined) {
    headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(body);
  }
  let res;
  try {
    res = await fetch(BASE + path, init);
  } catch {
    throw new ApiError(0, 'network', 'no connection');
  }
  if (res.status === 204) return null;
  const data = await res.json().catch(() => ({}));
  if (!res.ok) {
    const e = data.error || {};
    const err = new ApiError(res.status, e.code || 'error', e.message || `${res.status}`,
      Number(res.headers.get('Retry-After') || 0));
    if (res.status === 401 && auth) onUnauthorized(err);
    throw err;
  }
  return data;
}

export const api = {
  redeem: (code) => request('POST', '/pairing/redeem', { code }, { auth: false }),
  home: () => request('GET', '/tablet/home'),
  seen: (id, ask) => request('POST', '/tablet/seen', { occurrence_id: id, ask }),
  answerReminder: (id, action) => request('POST', `/reminders/occurrences/${encodeURIComponent(id)}/${action}`),
  help: () => request('POST', '/emergencies', { kind: 'help', source: 'tablet' }),
  emergencies: () => request('GET', '/emergencies?state=open'),
  emergency: (id) => request('GET', `/emergencies/${encodeURIComponent(id)}`),
  answerEmergency: (id, answer) => request('POST', `/emergencies/${encodeURIComponent(id)}/answer`, { answer }),
  activity: (result) => request('POST', '/tablet/activities', result),
  guide: (location) => request('POST', '/services/take-me', { to: location }),
  task: (id) => request('GET', `/tasks/${encodeURIComponent(id)}`),
  answerService: (id, answer) => request('POST', `/services/tasks/${encodeURIComponent(id)}/answer`, { answer }),
  cancelTask: (id) => request('DELETE', `/tasks/${encodeURIComponent(id)}`),
};

// ---- the stream ----------------------------------------------------------------------------------------
// Heartbeat both ways: the kiosk pings every PING_EVERY and the server pings back; a socket that has carried
// nothing for STALE_AFTER is dead (a network drop closes nothing by itself): it is dropped and opened again,
// with backoff. The server closes a silent kiosk's socket the same way ([websocket] stale_after).
const PING_EVERY = 3000; // [ms]
const STALE_AFTER = 9000; // [ms]
const RETRY_MIN = 1000; // [ms]
const RETRY_MAX = 15000; // [ms]

export class Stream {
  // ticketPath: where the one-shot ticket comes from (an app page's bridge: /tablet/apps/{id}/ticket)
  constructor(topics, onMessage, onState, ticketPath = '/auth/ws-ticket') {
    this.ticketPath = ticketPath;
    this.topics = topics;
    this.onMessage = onMessage;
    this.onState = onState;
    this.ws = null;
    this.retry = RETRY_MIN;
    this.stopped = false;
    this.timer = null; // the reconnect
    this.beat = null; // the heartbeat while open
    this.lastRx = 0;
    window.addEventListener('online', () => this.now());
  }

  async open() {
    this.timer = null;
    if (this.stopped) return;
    let ws;
    try {
      const { ticket } = await request('POST', this.ticketPath);
      const scheme = location.protocol === 'https:' ? 'wss' : 'ws';
      ws = new WebSocket(`${scheme}://${location.host}${BASE}/ws?ticket=${encodeURIComponent(ticket)}`);
    } catch (err) {
      this.later(err);
      return;
    }
    this.ws = ws;
    ws.addEventListener('open', () => {
      if (ws !== this.ws) return;
      this.retry = RETRY_MIN;
      this.lastRx = Date.now();
      this.send({ op: 'ping' });
      for (const topic of this.topics) this.send({ op: 'subscribe', topic });
      this.beat = setInterval(() => this.heartbeat(), 1000);
      this.onState(true);
    });
    ws.addEventListener('message', (ev) => {
      if (ws !== this.ws) return;
      this.lastRx = Date.now();
      let msg;
      try {
        msg = JSON.parse(ev.data);
      } catch {
        return;
      }
      if (msg.type === 'ping') this.send({ op: 'pong' });
      else if (msg.type !== 'pong') this.onMessage(msg);
    });
    ws.addEventListener('close', () => {
      if (ws === this.ws) this.later();
    });
  }

  send(obj) {
    try {
      this.ws.send(JSON.stringify(obj));
    } catch {
      // closing: the heartbeat notices
    }
  }

  heartbeat() {
    const silent = Date.now() - this.lastRx;
    if (silent > STALE_AFTER) {
      const ws = this.ws;
      this.later(); // this.ws is null first: the dead socket's own close event changes nothing
      try {
        ws.close(4408, 'heartbeat timeout');
      } catch {
        // gone already
      }
    } else if (silent >= PING_EVERY - 500) this.send({ op: 'ping' });
  }

  later(err) {
    this.ws = null;
    clearInterval(this.beat);
    this.beat = null;
    if (this.stopped || (err && err.status === 401)) return;
    this.onState(false);
    clearTimeout(this.timer);
    const wait = this.retry * (0.8 + 0.4 * Math.random()); // jitter: a ward of kiosks does not come back in step
    this.timer = setTimeout(() => this.open(), wait);
    this.retry = Math.min(this.retry * 2, RETRY_MAX);
  }

  now() {
    // the network is back (the browser says so): try at once instead of waiting out the backoff
    if (this.stopped || this.ws || !this.timer) return;
    clearTimeout(this.timer);
    this.retry = RETRY_MIN;
    this.open();
  }

  close() {
    this.stopped = true;
    clearTimeout(this.timer);
    clearInterval(this.beat);
    if (this.ws) this.ws.close();
  }
}
