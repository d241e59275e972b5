// Keep-out zones (polygons) and virtual walls (polylines) drawn on the main map: click to add vertices, "Finish"
// closes the shape, "Save" sends them (PUT /mapping/keepout) and the costmap treats them as lethal at once.

import { request } from './api.js';

const $ = (id) => document.getElementById(id);
const FILL = 'rgba(198, 40, 40, 0.25)';
const EDGE = '#c62828';

export class KeepOutEditor {
  constructor({ mapView, onInfo, onError }) {
    this.view = mapView;
    this.onInfo = onInfo;
    this.onError = onError;
    this.zones = [];
    this.walls = [];
    this.draft = [];
    this.mode = null; // 'zone' | 'wall' | null
    mapView.layers.push(() => this.draw());
    mapView.canvas.addEventListener('pointerdown', (e) => this.add(e));
    $('keepout-zone').addEventListener('click', () => this.setMode('zone'));
    $('keepout-wall').addEventListener('click', () => this.setMode('wall'));
    $('keepout-finish').addEventListener('click', () => this.finish());
    $('keepout-clear').addEventListener('click', () => this.clearAll());
    $('keepout-save').addEventListener('click', () => this.save());
    document.addEventListener('keydown', (e) => {
      if (e.key === 'Escape' && this.mode) this.setMode(null);
    });
  }

  async load() {
    try {
      const k = await request('GET', '/mapping/keepout');
      this.zones = k.zones.map((z) => z.map(([x, y]) => ({ x, y })));
      this.walls = k.walls.map((w) => w.map(([x, y]) => ({ x, y })));
      this.render();
    } catch (err) {
      if (err.status !== 401 && err.status !== 503) this.onError(`Keep-out zones: ${err.message}`);
    }
  }

  clear() {
    this.zones = [];
    this.walls = [];
    this.setMode(null);
  }

  setMode(mode) {
    this.mode = mode;
    this.draft = [];
    this.view.canvas.classList.toggle('picking', Boolean(mode));
    $('keepout-zone').setAttribute('aria-pressed', String(mode === 'zone'));
    $('keepout-wall').setAttribute('aria-pressed', String(mode === 'wall'));
    this.render();
  }

  add(e) {
    if (!this.mode || e.button !== 0) return;
    const p = this.view.toMap(e.clientX, e.clientY);
    if (!p) return;
    e.preventDefault();
    this.draft.push(p);
    this.render();
  }

  finish() {
    const need = this.mode === 'zone' ? 3 : 2;
    if (this.mode && this.draft.length >= need) (this.mode === 'zone' ? this.zones : this.walls).push(this.draft);
    else if (this.mode) this.onError(`A ${this.mode} needs at least ${need} points.`);
    this.setMode(null);
  }

  clearAll() {
    this.zones = [];
    this.walls = [];
    this.setMode(null);
  }

  async save() {
    const pts = (shape) => shape.map((p) => [p.x, p.y]);
    try {
      const res = await request('PUT', '/mapping/keepout', { zones: this.zones.map(pts), walls: this.walls.map(pts) });
      this.onInfo(`Keep-out saved: ${res.zones.length} zones, ${res.walls.length} walls (${res.cells} cells lethal).`);
    } catch (err) {
      this.onError(`Keep-out zones: ${err.message}`);
    }
  }

  render() {
    const n = this.draft.length;
    $('keepout-hint').textContent = this.mode
      ? `Click the map to add ${this.mode === 'zone' ? 'zone corners' : 'wall points'} (${n} so far), then Finish.`
      : `${this.zones.length} keep-out zones, ${this.walls.length} virtual walls.`;
    $('keepout-finish').disabled = !this.mode;
    this.view.canvas.dataset.keepout = String(this.zones.length + this.walls.length);
    this.view.request();
  }

  draw() {
    const { ctx } = this.view;
    const dpr = window.devicePixelRatio || 1;
    const path = (shape, close) => {
      ctx.beginPath();
      shape.forEach((p, i) => {
        const [px, py] = this.view.toPx(p.x, p.y);
        if (i === 0) ctx.moveTo(px, py);
        else ctx.lineTo(px, py);
      });
      if (close) ctx.closePath();
    };
    ctx.lineWidth = 2 * dpr;
    ctx.strokeStyle = EDGE;
    for (const z of this.zones) {
      path(z, true);
      ctx.fillStyle = FILL;
      ctx.fill();
      ctx.stroke();
    }
    ctx.lineWidth = 4 * dpr;
    for (const w of this.walls) {
      path(w, false);
      ctx.stroke();
    }
    if (this.draft.length) {
      ctx.setLineDash([6 * dpr, 4 * dpr]);
      ctx.lineWidth = 2 * dpr;
      path(this.draft, this.mode === 'zone');
      ctx.stroke();
      ctx.setLineDash([]);
      ctx.fillStyle = EDGE;
      for (const p of this.draft) {
        const [px, py] = this.view.toPx(p.x, p.y);
        ctx.fillRect(px - 3 * dpr, py - 3 * dpr, 6 * dpr, 6 * dpr);
      }
    }
  }
}
