// The approach planner's cost field on the map canvas (paper Fig. 3 b–f): one square per candidate cell (side =
// the plan's resolution, placed through MapView.toPx), coloured by the chosen term on the viridis ramp (low =
// good), unreached cells (null) grey and hatched, and the chosen goal pose as an arrow. The line-of-sight term
// c_vis is 0 (the person can be seen) or 1 (hidden: the cell is never chosen), drawn at the ramp's two ends.

import { rampCss } from './colorramp.js';

const CELL_ALPHA = 0.85;
const GOAL_LEN = 0.6; // [m]
const patterns = new WeakMap(); // ctx -> hatch pattern

const dpr = () => window.devicePixelRatio || 1;

/** field: {plan, term, min, max} from ApproachCosts; returns the number of cells drawn. */
export function drawApproach(view, field) {
  if (!field || !field.plan || !field.plan.cells) return 0;
  const { plan, term, min, max } = field;
  const { cells } = plan;
  const values = cells[term] || [];
  const n = Math.min(cells.x.length, cells.y.length, values.length);
  const half = plan.resolution / 2;
  const span = max - min;
  const { ctx } = view;
  ctx.save();
  ctx.globalAlpha = CELL_ALPHA;
  for (let i = 0; i < n; i += 1) {
    const [x0, y0] = view.toPx(cells.x[i] - half, cells.y[i] + half).map(Math.round);
    const [x1, y1] = view.toPx(cells.x[i] + half, cells.y[i] - half).map(Math.round);
    const v = values[i];
    ctx.fillStyle = v == null ? hatch(ctx) : rampCss(span > 0 ? (v - min) / span : 0);
    ctx.fillRect(x0, y0, Math.max(1, x1 - x0), Math.max(1, y1 - y0));
  }
  ctx.restore();
  if (plan.goal) drawGoal(view, plan.goal);
  return n;
}

/** The chosen approach pose: a white arrow with a dark outline, readable on every colour of the ramp. */
function drawGoal(view, goal) {
  const { ctx } = view;
  const d = dpr();
  const [cx, cy] = view.toPx(goal.x, goal.y);
  const [hx, hy] = view.toPx(goal.x + GOAL_LEN * Math.cos(goal.theta), goal.y + GOAL_LEN * Math.sin(goal.theta));
  const a = Math.atan2(hy - cy, hx - cx);
  const s = 10 * d;
  const shape = () => {
    ctx.beginPath();
    ctx.arc(cx, cy, 5 * d, 0, 2 * Math.PI);
    ctx.moveTo(cx, cy);
    ctx.lineTo(hx, hy);
    ctx.moveTo(hx - s * Math.cos(a - 0.45), hy - s * Math.sin(a - 0.45));
    ctx.lineTo(hx, hy);
    ctx.lineTo(hx - s * Math.cos(a + 0.45), hy - s * Math.sin(a + 0.45));
  };
  ctx.save();
  ctx.lineCap = ctx.lineJoin = 'round';
  shape();
  ctx.strokeStyle = '#1b1b1b';
  ctx.lineWidth = 5.5 * d;
  ctx.stroke();
  shape();
  ctx.strokeStyle = '#ffffff';
  ctx.lineWidth = 2.5 * d;
  ctx.stroke();
  ctx.restore();
}

function hatch(ctx) {
  let p = patterns.get(ctx);
  if (p) return p;
  const size = Math.round(6 * dpr());
  const c = document.createElement('canvas');
  c.width = c.height = size;
  const g = c.getContext('2d');
  g.fillStyle = '#c9c9c9';
  g.fillRect(0, 0, size, size);
  g.strokeStyle = '#6e6e6e';
  g.lineWidth = Math.max(1, dpr());
  g.beginPath();
  g.moveTo(0, size);
  g.lineTo(size, 0);
  g.stroke();
  p = ctx.createPattern(c, 'repeat');
  patterns.set(ctx, p);
  return p;
}
