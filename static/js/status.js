// Renders the robot's status (the WebSocket state or GET /status): safety banner, localization banner, mode,
// pose, speed, battery, bumper. Pure DOM updates; no requests.

const MODES = {
  idle: 'Idle – ready',
  teleop: 'Driving by hand',
  task: 'Driving by itself (task)',
  estop: 'Emergency stop',
  bumper: 'Bumper contact – stopped',
  bumper_unknown: 'Bumper not read yet – stopped',
  lidar_stale: 'Lidar data stale – stopped',
  drive_stale: 'Drive link lost – stopped',
  stopping: 'Server shutting down',
};

const $ = (id) => document.getElementById(id);
const deg = (rad) => (rad * 180) / Math.PI;

function setText(id, text, cls = '') {
  const el = $(id);
  if (!el) return;
  if (el.textContent !== text) el.textContent = text;
  el.className = cls;
}

export function renderStatus(s) {
  if (!s) return;
  renderSafety(s);
  setText('mode', MODES[s.mode] || s.mode || '–', s.mode && !['idle', 'teleop', 'task'].includes(s.mode) ? 'warn' : '');
  if (s.pose) {
    const { x, y, theta } = s.pose;
    setText('pose', `x ${x.toFixed(2)} m, y ${y.toFixed(2)} m, heading ${deg(theta).toFixed(0)}°`);
  }
  if (s.velocity) {
    const { linear, angular } = s.velocity;
    setText('speed', `${linear.toFixed(2)} m/s, turning ${deg(angular).toFixed(0)}°/s`);
  }
  renderBattery(s.battery);
  setText('bumper', s.bumper ? 'Pressed – robot stopped' : 'Free', s.bumper ? 'alert' : 'ok');
  renderLocalization(s.localization);
  const sim = $('sim-badge');
  if (sim) sim.hidden = !s.simulated;
}

const QUALITY = {
  ok: ['Localization OK – the robot knows where it is.', 'loc-state loc-ok', 'ok'],
  degraded: ['Localization uncertain – the robot drives by itself only with care. Check its pose on the map.',
    'loc-state loc-degraded', 'warn'],
  lost: ['ROBOT IS LOST – it will not drive by itself. Use “Set pose” to show it where it is.',
    'loc-state loc-lost', 'alert'],
};

/** The prominent banner in the safety card and the detail line (σ, inliers) in the robot card. */
function renderLocalization(loc) {
  const q = loc && loc.quality;
  const [text, cls, detailCls] = QUALITY[q] || ['Localization: no data yet.', 'loc-state', 'muted'];
  setText('loc-state', text, cls);
  const banner = $('loc-state');
  if (banner) banner.dataset.quality = q || '';
  document.body.classList.toggle('loc-lost', q === 'lost');
  if (!loc || !q) {
    setText('localization', '–');
    return;
  }
  const parts = [q];
  if (typeof loc.sigma_xy === 'number') parts.push(`±${(loc.sigma_xy * 100).toFixed(1)} cm`);
  if (typeof loc.sigma_theta === 'number') parts.push(`±${deg(loc.sigma_theta).toFixed(1)}°`);
  if (typeof loc.inlier_fraction === 'number') parts.push(`${Math.round(loc.inlier_fraction * 100)} % scan match`);
  setText('localization', parts.join(', '), detailCls);
}

function renderSafety(s) {
  const latched = Boolean(s.estop);
  document.body.classList.toggle('estop-latched', latched);
  const reason = s.estop_reason ? ` (reason: ${s.estop_reason})` : '';
  setText(
    'estop-state',
    latched ? `E-STOP ACTIVE – motors are off${reason}` : 'Ready – motors enabled',
    latched ? 'estop-state latched' : 'estop-state clear',
  );
  const release = $('release');
  if (release) release.disabled = !latched;
}

function renderBattery(b) {
  if (!b) {
    setText('battery', 'no data', 'muted');
    return;
  }
  const pct = `${Math.round(b.percentage * 100)} %`;
  const extra = b.charging ? ', charging' : '';
  const text = `${pct} (${b.voltage.toFixed(1)} V${extra})${b.low ? ' – LOW, please charge' : ''}`;
  setText('battery', text, b.low ? 'alert' : 'ok');
}

/** The axis panel's read-only part; returns the axis limits for the controls. */
export function renderAxis(axis) {
  if (!axis) return;
  const h = typeof axis.height === 'number' ? `${axis.height.toFixed(2)} m` : 'unknown';
  const parts = [`Now ${h}`];
  if (axis.moving && typeof axis.target === 'number') parts.push(`moving to ${axis.target.toFixed(2)} m`);
  if (!axis.homed) parts.push(axis.moving ? 'homing…' : 'not homed yet');
  if (axis.fault) parts.push(`fault: ${axis.fault}`);
  setText('axis-state', parts.join(' · '), axis.fault ? 'hint alert' : 'hint');
}
