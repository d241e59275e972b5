// The map canvas: the static map (north up), the costmap overlay, the approach cost field (approachlayer.js), the
// robot's footprint and heading, the latest lidar points, the navigation layers (path, goal, named locations, the
// pose being picked; navlayers.js) and the tracked persons (personlayer.js).
// Map -> canvas: px = (x - x_min) / res * scale, py = (y_max - y) / res * scale (scale = device px per cell);
// toMap() inverts it for pointer events (CSS px -> device px -> map metres).

import { drawApproach } from './approachlayer.js';
import { drawLocations, drawOverlay, drawPick, drawTask } from './navlayers.js';
import { drawPersons } from './personlayer.js';

const COLORS = {
  free: [250, 249, 246],
  occupied: [52, 64, 78],
  unknown: [222, 227, 232],
  robot: 'rgba(42, 127, 143, 0.28)',
  robotEdge: '#1f6774',
  estop: '#c62828',
  scan: '#e07a2f',
  text: '#33414f',
};
const SCAN_MAX_AGE = 2000; // [ms] older scans are not drawn
const UNKNOWN_SHADE = 205;

export class MapView {
  constructor(canvas, wrap) {
    this.canvas = canvas;
    this.wrap = wrap;
    this.ctx = canvas.getContext('2d');
    this.meta = null;
    this.image = null; // tinted map, one pixel per cell
    this.state = null;
    this.scan = null;
    this.scanAt = 0;
    this.showScan = true;
    this.overlay = null; // {image, meta} of the costmap, or null
    this.locations = {};
    this.persons = [];
    this.personsStale = false;
    this.approach = null; // {plan, term, min, max} of the approach cost field, or null
    this.pick = null; // {x, y, theta|null, mode} while the user chooses a pose
    this.layers = []; // more layers: functions drawing on this view after the built-in ones
    this.scale = 1;
    this.pending = false;
    this.frames = 0;
    new ResizeObserver(() => this.resize()).observe(wrap);
    window.addEventListener('resize', () => this.resize());
  }

  setMap(meta, bitmap) {
    this.meta = meta;
    this.image = tint(bitmap);
    this.resize();
    this.canvas.dataset.map = 'loaded';
  }

  clear() {
    this.meta = this.image = this.state = this.scan = this.overlay = this.pick = this.approach = null;
    this.locations = {};
    this.persons = [];
    delete this.canvas.dataset.map;
    this.canvas.dataset.scanPoints = '0';
  }

  setState(state) {
    this.state = state;
    this.request();
  }

  setScan(scan) {
    this.scan = scan;
    this.scanAt = performance.now();
    this.request();
  }

  setShowScan(show) {
    this.showScan = show;
    this.request();
  }

  setOverlay(overlay) {
    this.overlay = overlay;
    this.request();
  }

  setLocations(locations) {
    this.locations = locations || {};
    this.request();
  }

  setPersons(persons, stale = false) {
    this.persons = persons || [];
    this.personsStale = stale;
    this.request();
  }

  setApproach(field) {
    this.approach = field;
    this.request();
  }

  setPick(pick) {
    this.pick = pick;
    this.request();
  }

  resize() {
    if (!this.meta) return;
    const dpr = window.devicePixelRatio || 1;
    const maxW = Math.max(200, this.wrap.clientWidth);
    const maxH = Math.max(240, window.innerHeight * 0.7);
    const cssScale = Math.min(maxW / this.meta.width, maxH / this.meta.height);
    const w = Math.floor(this.meta.width * cssScale);
    const h = Math.floor(this.meta.height * cssScale);
    if (this.canvas.width !== Math.round(w * dpr) || this.canvas.height !== Math.round(h * dpr)) {
      this.canvas.style.width = `${w}px`;
      this.canvas.style.height = `${h}px`;
      this.canvas.width = Math.round(w * dpr);
      this.canvas.height = Math.round(h * dpr);
    }
    this.scale = this.canvas.width / this.meta.width;
    this.request();
  }

  request() {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      this.draw();
    });
  }

  toPx(x, y) {
    const { extent, resolution } = this.meta;
    return [((x - extent.x_min) / resolution) * this.scale, ((extent.y_max - y) / resolution) * this.scale];
  }

  /** A pointer position (clientX/Y, CSS px) in map metres, or null outside the map. */
  toMap(clientX, clientY) {
    if (!this.meta) return null;
    const c = this.canvas;
    const rect = c.getBoundingClientRect();
    const cssW = c.clientWidth || rect.width;
    const cssH = c.clientHeight || rect.height;
    if (!cssW || !cssH) return null;
    const devX = ((clientX - rect.left - c.clientLeft) * c.width) / cssW;
    const devY = ((clientY - rect.top - c.clientTop) * c.height) / cssH;
    const { extent, resolution } = this.meta;
    const x = extent.x_min + (devX / this.scale) * resolution;
    const y = extent.y_max - (devY / this.scale) * resolution;
    if (x < extent.x_min || x > extent.x_max || y < extent.y_min || y > extent.y_max) return null;
    return { x, y };
  }

  draw() {
    if (!this.meta || !this.image) return;
    const { ctx, canvas } = this;
    ctx.setTransform(1, 0, 0, 1, 0, 0);
    ctx.imageSmoothingEnabled = this.scale < 1;
    ctx.drawImage(this.image, 0, 0, canvas.width, canvas.height);
    const costmap = drawOverlay(this, this.overlay);
    const cells = drawApproach(this, this.approach);
    const points = this.showScan ? this.drawScan() : 0;
    const pathPoints = drawTask(this, this.state && this.state.task);
    const locations = drawLocations(this, this.locations);
    const persons = drawPersons(this, this.persons, { stale: this.personsStale });
    this.drawRobot();
    drawPick(this, this.pick);
    for (const layer of this.layers) layer(this);
    this.drawScaleBar();
    this.frames += 1;
    Object.assign(canvas.dataset, {
      frames: String(this.frames),
      scanPoints: String(points),
      costmap: costmap ? 'shown' : 'hidden',
      pathPoints: String(pathPoints),
      locations: String(locations),
      persons: String(persons),
      approach: this.approach ? 'shown' : 'hidden',
      approachCells: String(cells),
      approachTerm: this.approach ? this.approach.term : '',
    });
  }

  drawScan() {
    const scan = this.scan;
    if (!scan || performance.now() - this.scanAt > SCAN_MAX_AGE) return 0;
    const pts = scan.points || [];
    const size = Math.max(2 * (window.devicePixelRatio || 1), (0.05 / this.meta.resolution) * this.scale);
    this.ctx.fillStyle = COLORS.scan;
    for (let i = 0; i + 1 < pts.length; i += 2) {
      const [px, py] = this.toPx(pts[i], pts[i + 1]);
      this.ctx.fillRect(px - size / 2, py - size / 2, size, size);
    }
    return pts.length / 2;
  }

  drawRobot() {
    const s = this.state;
    if (!s || !s.pose) return;
    const { ctx } = this;
    const { x, y, theta } = s.pose;
    const radius = (s.footprint && s.footprint.radius) || 0.25;
    const [cx, cy] = this.toPx(x, y);
    const rPx = (radius / this.meta.resolution) * this.scale;
    const edge = s.estop ? COLORS.estop : COLORS.robotEdge;
    const lw = Math.max(1.5, this.scale * 0.4);

    ctx.beginPath();
    ctx.arc(cx, cy, rPx, 0, 2 * Math.PI);
    ctx.fillStyle = COLORS.robot;
    ctx.fill();
    ctx.lineWidth = lw;
    ctx.strokeStyle = edge;
    ctx.stroke();

    const [hx, hy] = this.toPx(x + 1.6 * radius * Math.cos(theta), y + 1.6 * radius * Math.sin(theta));
    ctx.beginPath();
    ctx.moveTo(cx, cy);
    ctx.lineTo(hx, hy);
    ctx.lineWidth = lw * 1.4;
    ctx.lineCap = 'round';
    ctx.stroke();
  }

  drawScaleBar() {
    const { ctx, canvas } = this;
    const dpr = window.devicePixelRatio || 1;
    const len = (1 / this.meta.resolution) * this.scale; // 1 m
    const x0 = 10 * dpr;
    const y0 = canvas.height - 10 * dpr;
    ctx.fillStyle = 'rgba(255, 255, 255, 0.85)';
    ctx.fillRect(x0 - 6 * dpr, y0 - 20 * dpr, len + 44 * dpr, 26 * dpr);
    ctx.strokeStyle = COLORS.text;
    ctx.lineWidth = 2 * dpr;
    ctx.beginPath();
    ctx.moveTo(x0, y0 - 6 * dpr);
    ctx.lineTo(x0, y0);
    ctx.lineTo(x0 + len, y0);
    ctx.lineTo(x0 + len, y0 - 6 * dpr);
    ctx.stroke();
    ctx.fillStyle = COLORS.text;
    ctx.font = `${12 * dpr}px system-ui, sans-serif`;
    ctx.fillText('1 m', x0 + len + 6 * dpr, y0);
  }
}

/** A calmer palette for the map_saver shades: occupied 0 … free 254, unknown 205. */
function tint(bitmap) {
  const c = document.createElement('canvas');
  c.width = bitmap.width;
  c.height = bitmap.height;
  const ctx = c.getContext('2d');
  ctx.drawImage(bitmap, 0, 0);
  const img = ctx.getImageData(0, 0, c.width, c.height);
  const d = img.data;
  for (let i = 0; i < d.length; i += 4) {
    const v = d[i];
    let rgb;
    if (v === UNKNOWN_SHADE) rgb = COLORS.unknown;
    else {
      const f = v / 254;
      rgb = COLORS.occupied.map((o, k) => o + (COLORS.free[k] - o) * f);
    }
    d[i] = rgb[0];
    d[i + 1] = rgb[1];
    d[i + 2] = rgb[2];
    d[i + 3] = 255;
  }
  ctx.putImageData(img, 0, 0);
  return c;
}
