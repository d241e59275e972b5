// The kiosk's link to the robot: REST calls with the tablet token kept in localStorage, and the WebSocket
// (one-shot ticket, topics reminders/emergencies/events) reconnecting on its own.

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
  answerReminder: (id, action) => request('POST', `/reminders/occurrences/${encodeURIComponent(id)}/${action}`),
  help: () => request('POST', '/emergencies', { kind: 'help', source: 'tablet' }),
  emergencies: () => request('GET', '/emergencies?state=open'),
  emergency: (id) => request('GET', `/emergencies/${encodeURIComponent(id)}`),
  answerEmergency: (id, answer) => request('POST', `/emergencies/${encodeURIComponent(id)}/answer`, { answer }),
  activity: (result) => request('POST', '/tablet/activities', result),
  guide: (location) => request('POST', '/tasks', { type: 'navigate', location }),
  task: (id) => request('GET', `/tasks/${encodeURIComponent(id)}`),
  cancelTask: (id) => request('DELETE', `/tasks/${encodeURIComponent(id)}`),
};

// ---- the stream ----------------------------------------------------------------------------------------
export class Stream {
  constructor(topics, onMessage, onState) {
    this.topics = topics;
    this.onMessage = onMessage;
    this.onState = onState;
    this.ws = null;
    this.retry = 1000;
    this.stopped = false;
  }

  async open() {
    if (this.stopped) return;
    try {
      const { ticket } = await request('POST', '/auth/ws-ticket');
      const scheme = location.protocol === 'https:' ? 'wss' : 'ws';
      this.ws = new WebSocket(`${scheme}://${location.host}${BASE}/ws?ticket=${encodeURIComponent(ticket)}`);
    } catch (err) {
      this.later(err);
      return;
    }
    this.ws.addEventListener('open', () => {
      this.retry = 1000;
      for (const topic of this.topics) this.ws.send(JSON.stringify({ op: 'subscribe', topic }));
      this.onState(true);
    });
    this.ws.addEventListener('message', (ev) => {
      let msg;
      try {
        msg = JSON.parse(ev.data);
      } catch {
        return;
      }
      this.onMessage(msg);
    });
    this.ws.addEventListener('close', () => this.later());
  }

  later(err) {
    this.ws = null;
    if (this.stopped || (err && err.status === 401)) return;
    this.onState(false);
    setTimeout(() => this.open(), this.retry);
    this.retry = Math.min(this.retry * 2, 15000);
  }

  close() {
    this.stopped = true;
    if (this.ws) this.ws.close();
  }
}
