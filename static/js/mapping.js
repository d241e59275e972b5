// The "Mapping" card: start/stop recording a drive, the live map growing (polled a few times a second, redrawn
// only when it changed) with the robot in it, the build's progress, the built maps and "Make active".

import { request } from './api.js';
import { KeepOutEditor } from './mappingzones.js';

const $ = (id) => document.getElementById(id);
const POLL_MS = 500; // [ms] status and live map refresh while recording or building
const IDLE_POLL_MS = 3000;

export class MappingPanel {
  /** @param {object} o mapView (the main map), onInfo, onError, reloadMap() after a map was made active */
  constructor({ mapView, onInfo, onError, reloadMap }) {
    this.onInfo = onInfo;
    this.onError = onError;
    this.reloadMap = reloadMap;
    this.canvas = $('mapping-live');
    this.version = -1;
    this.timer = null;
    this.running = false;
    this.keepout = new KeepOutEditor({ mapView, onInfo, onError });
    $('mapping-start').addEventListener('click', () => this.act(() => request('POST', '/mapping/start', {})));
    $('mapping-stop').addEventListener('click', () => this.act(() => request('POST', '/mapping/stop', {})));
    $('mapping-activate').addEventListener('click', () => this.activate());
  }

  start() {
    this.running = true;
    this.keepout.load();
    this.poll();
  }

  stop() {
    this.running = false;
    clearTimeout(this.timer);
    this.keepout.clear();
  }

  async act(call) {
    try {
      this.render(await call());
    } catch (err) {
      this.onError(`Mapping: ${err.message}`);
    }
  }

  async activate() {
    const name = $('mapping-maps').value;
    if (!name) return;
    try {
      const res = await request('POST', '/mapping/activate', { map: name });
      this.onInfo(`Map “${res.map}” is active; localization restarted at (${res.pose.x.toFixed(2)}, ${res.pose.y.toFixed(2)}) m.`);
      await this.reloadMap();
      this.keepout.load();
    } catch (err) {
      this.onError(`Make active: ${err.message}`);
    }
  }

  async poll() {
    clearTimeout(this.timer);
    if (!this.running) return;
    let st = null;
    try {
      st = await request('GET', '/mapping');
      this.render(st);
      if (st.online && st.online.version !== this.version) await this.drawLive(st.online);
    } catch (err) {
      if (err.status !== 401 && err.status !== 503) this.onError(`Mapping: ${err.message}`);
    }
    const busy = st && st.state !== 'idle';
    if (this.running) this.timer = setTimeout(() => this.poll(), busy ? POLL_MS : IDLE_POLL_MS);
  }

  render(st) {
    const recording = st.state === 'recording';
    $('mapping-start').disabled = st.state !== 'idle';
    $('mapping-stop').disabled = !recording;
    const parts = [`State: ${st.state}`];
    if (st.online) parts.push(`${st.online.scans} scans, ${st.online.keyframes} keyframes, ${st.online.loop_closures} loop closures`);
    if (st.recording && st.recording.counts) {
      const c = st.recording.counts;
      parts.push(`recorded ${c['/scan']} scans, ${c['/odom']} odometry, ${c['/virtual_scan']} virtual scans`);
    }
    $('mapping-state').textContent = parts.join(' · ');
    const b = st.build || {};
    const bar = $('mapping-progress');
    bar.hidden = !b.stage || b.stage === 'done' || b.stage === 'failed';
    bar.max = b.total || 1;
    bar.value = b.done || 0;
    let text = '';
    if (b.stage && !bar.hidden) text = `Building: ${b.stage} ${b.done}/${b.total}`;
    if (b.stage === 'done' && b.result) text = `Built “${b.result.map}”: ${b.result.keyframes} keyframes, ${b.result.loop_closures} loop closures in ${b.result.seconds} s.`;
    if (b.stage === 'failed') text = `Build failed: ${b.error}`;
    $('mapping-build').textContent = text;
    const select = $('mapping-maps');
    const current = select.value;
    const names = st.maps || [];
    if (select.dataset.names !== names.join('|')) {
      select.replaceChildren(...(names.length ? names : ['']).map((n) => new Option(n || 'No maps built yet', n)));
      select.dataset.names = names.join('|');
      if (names.includes(current)) select.value = current;
      else if (b.result && names.includes(b.result.map)) select.value = b.result.map;
    }
    $('mapping-activate').disabled = !names.length || st.state === 'building';
  }

  async drawLive(online) {
    const [meta, blob] = await Promise.all([request('GET', '/mapping/live'), request('GET', '/mapping/live.png', undefined, { as: 'blob' })]);
    const img = await createImageBitmap(blob);
    const c = this.canvas;
    const scale = Math.min(c.parentElement.clientWidth / img.width, 320 / img.height, 4);
    c.width = Math.max(1, Math.round(img.width * scale));
    c.height = Math.max(1, Math.round(img.height * scale));
    const ctx = c.getContext('2d');
    ctx.imageSmoothingEnabled = scale < 1;
    ctx.drawImage(img, 0, 0, c.width, c.height);
    const p = meta.pose;
    const px = ((p.x - meta.origin.x) / meta.resolution) * scale;
    const py = c.height - ((p.y - meta.origin.y) / meta.resolution) * scale;
    ctx.fillStyle = '#1f6774';
    ctx.beginPath();
    ctx.arc(px, py, Math.max(3, (0.25 / meta.resolution) * scale), 0, 2 * Math.PI);
    ctx.fill();
    ctx.strokeStyle = '#1f6774';
    ctx.lineWidth = 2;
    ctx.beginPath();
    ctx.moveTo(px, py);
    ctx.lineTo(px + 12 * Math.cos(p.theta), py - 12 * Math.sin(p.theta));
    ctx.stroke();
    this.version = online.version;
    c.dataset.version = String(online.version);
    img.close();
  }
}
