// Calls on the kiosk: the ringing screen (caller's name, a ring tone, big Accept / Decline), the in-call screen
// (the caller's video, Hang up), "A carer is looking in" for a look-in, and the Call button's contacts. The
// caller's drive commands arrive on the call's data channel and go on to the daemon over the kiosk's WebSocket.

import { CallPeer } from '/call/js/rtc.js';
import { request, token } from './api.js';
import { button, el, icon, speak, t } from './ui.js';

const FINAL = new Set(['declined', 'missed', 'ended', 'failed']);
const STAFF_KINDS = new Set(['look_in', 'emergency']);

// the tablet's camera and microphone; without a camera the microphone alone, without both the call still joins and
// the resident sees and hears the caller
async function callMedia() {
  const devices = navigator.mediaDevices;
  return devices.getUserMedia({ video: true, audio: true })
    .catch(() => devices.getUserMedia({ audio: true }))
    .catch(() => new MediaStream());
}

export class KioskCalls {
  constructor(stream) {
    this.stream = stream; // the kiosk's Stream: .send({op: 'call', ...})
    this.call = null;
    this.peer = null;
    this.media = null;
    this.joined = null;
    this.joinSent = false;
    this.ring = null;
    this.layer = el('section', { class: 'call-layer', id: 'call-layer', hidden: true, 'aria-live': 'polite' });
    document.body.append(this.layer);
    window.mobikaKiosk = { // for people debugging (and the browser test): the socket dropped as by the Wi-Fi
      state: null, stats: null, dropSocket: () => this.stream.ws && this.stream.ws.close() };
  }

  active() {
    return this.call !== null && !FINAL.has(this.call.state);
  }

  onTopic(data) {
    if (data.event !== 'state') return;
    const call = data.call;
    if (this.call && call.id !== this.call.id && this.active()) return;
    this.call = call;
    window.mobikaKiosk.state = call.state;
    document.body.dataset.call = FINAL.has(call.state) ? '' : call.state;
    if (call.state === 'ringing' && call.callee === 'robot') this.showRinging(call);
    else if (call.state === 'ringing' && call.kind === 'emergency') this.layer.hidden = true; // the dialogue stays
    else if (call.state === 'ringing') this.showCalling(call);
    else if (call.state === 'accepted') this.join(call);
    else if (FINAL.has(call.state)) this.end();
    else this.showLive(call);
  }

  onSignal(msg) {
    const id = msg.call && typeof msg.call === 'object' ? msg.call.id : msg.call; // joined carries the call itself
    if (!this.call || id !== this.call.id) return;
    if (msg.event === 'joined' && msg.peer && this.peer) this.peer.resync(); // we joined again
    else if (msg.event === 'joined' && msg.peer) this.connect(msg);
    else if (msg.event === 'joined') this.joined = msg;
    else if (msg.event === 'peer_joined' && this.peer) this.peer.resync(); // the caller joined again
    else if (msg.event === 'peer_joined' && this.joined) this.connect(this.joined);
    else if (['offer', 'answer', 'ice'].includes(msg.event) && this.peer) this.peer.receive(msg);
  }

  signal(kind, payload = {}) {
    this.stream.send({ op: 'call', kind, call: this.call.id, ...payload });
  }

  show(node) {
    this.layer.replaceChildren(node);
    this.layer.hidden = false;
  }

  showRinging(call) {
    this.startTone();
    const name = call.remote.name;
    speak(t('call_from', { name }));
    this.show(el('div', { class: 'prompt tone-calm', 'data-screen': 'call_ringing' },
      el('div', { class: 'prompt-head' }, this.avatar(call.remote),
        el('h1', { id: 'call-title' }, t('call_from', { name }))),
      el('div', { class: 'choices choices-2' },
        button([icon('ok', 'icon icon-btn'), t('call_accept')], 'btn-go btn-choice', () => this.answer(true),
          { 'data-action': 'call_accept' }),
        button(t('call_decline'), 'btn-calm btn-choice', () => this.answer(false),
          { 'data-action': 'call_decline' }))));
  }

  /** A caller's or contact's photo (a resident's contact's, fetched with the tablet's token) or their initial in a
   * circle; ``size`` a class: the ringing screen's large circle, or 'call-avatar-list' in the Call list. */
  avatar(remote, size = 'prompt-icon') {
    const initial = (remote.name || '?').trim().charAt(0).toLocaleUpperCase() || '?';
    const box = el('div', { class: `${size} call-avatar`, 'data-avatar': 'initial', 'aria-hidden': 'true' },
      el('span', { class: 'call-initial' }, initial));
    if (remote.photo) this.loadPhoto(box, remote.photo);
    return box;
  }

  async loadPhoto(box, path) {
    try {
      const res = await fetch(path, { headers: { Authorization: `Bearer ${token()}` }, cache: 'no-store' });
      if (!res.ok) return; // the initial stays
      const img = el('img', { class: 'call-photo', alt: '' });
      img.src = URL.createObjectURL(await res.blob());
      img.addEventListener('load', () => URL.revokeObjectURL(img.src), { once: true });
      box.replaceChildren(img);
      box.dataset.avatar = 'photo';
    } catch {
      // no connection: the initial stays
    }
  }

  showCalling(call) {
    this.show(el('div', { class: 'prompt tone-calm', 'data-screen': 'call_calling' },
      el('h1', {}, t('call_calling', { name: call.remote.name })),
      el('div', { class: 'choices choices-1' },
        button(t('call_hang_up'), 'btn-calm btn-choice', () => this.hangUp(), { 'data-action': 'call_hang_up' }))));
  }

  showLive(call) {
    this.stopTone();
    if (this.layer.querySelector('[data-screen="call_live"]')) {
      this.layer.querySelector('.call-state').textContent = t(`call_${call.state}`);
      return;
    }
    const banner = STAFF_KINDS.has(call.kind)
      ? el('p', { class: 'call-banner', role: 'alert' }, t('call_looking_in')) : null;
    this.remoteVideo = el('video', { class: 'call-remote', autoplay: true, playsinline: true, muted: true });
    this.remoteVideo.muted = true; // autoplay is allowed muted; the sound comes on with the resident's first touch
    this.show(el('div', { class: 'call-live', 'data-screen': 'call_live' },
      banner,
      el('h1', { class: 'call-name' }, call.remote.name),
      this.remoteVideo,
      el('p', { class: 'call-state' }, t(`call_${call.state}`)),
      el('div', { class: 'choices choices-1' },
        button(t('call_hang_up'), 'btn-help btn-choice', () => this.hangUp(), { 'data-action': 'call_hang_up' }))));
    this.layer.addEventListener('pointerdown', () => { if (this.remoteVideo) this.remoteVideo.muted = false; },
      { once: true });
    if (this.remoteStream) this.remoteVideo.srcObject = this.remoteStream;
  }

  async answer(yes) {
    this.stopTone();
    await request('POST', `/calls/${this.call.id}/${yes ? 'accept' : 'decline'}`).catch(() => {});
  }

  async hangUp() {
    await request('POST', `/calls/${this.call.id}/hangup`).catch(() => {});
  }

  async join(call) {
    this.stopTone();
    this.showLive(call);
    if (STAFF_KINDS.has(call.kind)) speak(t('call_looking_in'));
    if (!this.media) this.media = await callMedia();
    if (!this.media.getVideoTracks().length) this.layer.querySelector('.call-state').textContent = t('call_no_camera');
    this.joinSent = true;
    this.signal('join');
  }

  // the kiosk's socket is back (the Wi-Fi dropped): catch up on the call's state and join it again
  async reconnected() {
    if (!this.active()) return;
    const call = await request('GET', `/calls/${this.call.id}`).catch(() => null);
    if (call && call.state !== this.call.state) this.onTopic({ event: 'state', call });
    if (this.joinSent && this.active()) this.signal('join');
  }

  connect(joined) {
    this.joined = null;
    if (this.peer) return;
    this.peer = new CallPeer({
      signal: (kind, payload) => this.signal(kind, payload), polite: joined.polite, iceServers: joined.ice_servers,
      media: this.media,
      onTrack: (stream) => { this.remoteStream = stream; if (this.remoteVideo) this.remoteVideo.srcObject = stream; },
      onState: (s) => this.signal('peer', { state: s }),
      onChannel: (channel) => {
        channel.onmessage = (ev) => this.relayDrive(ev.data);
      },
    });
    this.statsTimer = setInterval(async () => {
      if (this.peer) window.mobikaKiosk.stats = await this.peer.stats();
    }, 1000);
  }

  relayDrive(data) {
    let cmd;
    try {
      cmd = JSON.parse(data);
    } catch {
      return;
    }
    if (typeof cmd.linear !== 'number' || typeof cmd.angular !== 'number') return;
    const { linear, angular, seq, sent } = cmd;
    this.signal('drive', { linear, angular, seq, sent, via: 'datachannel' });
  }

  end() {
    this.stopTone();
    clearInterval(this.statsTimer);
    if (this.peer) this.peer.close();
    this.peer = null;
    this.joinSent = false;
    this.remoteStream = null;
    this.remoteVideo = null;
    if (this.media) for (const track of this.media.getTracks()) track.stop();
    this.media = null;
    this.layer.hidden = true;
    this.layer.replaceChildren();
    document.body.dataset.call = '';
  }

  // a ring tone drawn with WebAudio (no sound file): two tones, repeated while it rings
  startTone() {
    this.stopTone();
    try {
      const ctx = new AudioContext();
      const beep = () => {
        for (const [f, at] of [[880, 0], [660, 0.4]]) {
          const o = ctx.createOscillator();
          const g = ctx.createGain();
          o.frequency.value = f;
          g.gain.value = 0.2;
          o.connect(g).connect(ctx.destination);
          o.start(ctx.currentTime + at);
          o.stop(ctx.currentTime + at + 0.35);
        }
      };
      beep();
      this.ring = { ctx, timer: setInterval(beep, 2000) };
    } catch {
      this.ring = null;
    }
  }

  stopTone() {
    if (!this.ring) return;
    clearInterval(this.ring.timer);
    this.ring.ctx.close().catch(() => {});
    this.ring = null;
  }

  // the Call button: the nurse, and the resident's guests whose call page is open now
  async contacts(residentId) {
    const query = residentId ? `?resident_id=${encodeURIComponent(residentId)}` : '';
    return request('GET', `/calls/contacts${query}`);
  }

  async place(contact, residentId) {
    const body = contact.to === 'guest' ? { to: 'guest', link: contact.link } : { to: 'staff' };
    if (residentId) body.resident_id = residentId;
    this.call = await request('POST', '/calls', body);
    this.showCalling(this.call);
  }
}
