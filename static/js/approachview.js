// The "Approach costs" card (paper Fig. 3 b–f): while "Show on map" is ticked, GET /approach/plan for the chosen
// person and mode about twice a second (one request at a time; the next is timed from the end of the last), and
// hand the chosen term's field to the map (approachlayer.js) with its min/max for the legend. Switching the term
// redraws from the last answer at once. A running approach task preselects its person.

import { api } from './api.js';
import { rampGradient } from './colorramp.js';

const REFRESH_MS = 500;
const TERMS = {
  c_cm: 'costmap', c_path: 'path', c_dist: 'distance', c_angle: 'angle', c_vis: 'line of sight (0 seen, 1 hidden)',
  total: 'total',
};

const $ = (id) => document.getElementById(id);
const deg = (rad) => Math.round((rad * 180) / Math.PI);
const num = (v) => (Math.abs(v) >= 100 ? v.toFixed(0) : v.toFixed(2));

export class ApproachCosts {
  /** @param {object} o onField({plan, term, min, max} | null) to draw it (MapView.setApproach) */
  constructor({ onField }) {
    this.onField = onField;
    this.toggle = $('show-approach');
    this.person = $('approach-person');
    this.mode = $('approach-mode');
    this.shown = false;
    this.plan = null;
    this.busy = false;
    this.again = false; // a change arrived while a request was out: ask again as soon as it is back
    this.generation = 0; // bumped by every change of person/mode and by hide: older answers are dropped
    this.timer = null;
    this.followed = null; // the approach task whose person was preselected
    $('approach-ramp').style.background = rampGradient();
    this.toggle.addEventListener('change', () => (this.toggle.checked ? this.show() : this.hide()));
    this.person.addEventListener('change', () => this.changed());
    this.mode.addEventListener('change', () => this.changed());
    for (const r of document.querySelectorAll('input[name="approach-term"]')) {
      r.addEventListener('change', () => this.draw());
    }
  }

  get term() {
    const r = document.querySelector('input[name="approach-term"]:checked');
    return r ? r.value : 'total';
  }

  /** The tracked persons fill the select; the chosen one stays chosen (marked) while it is not tracked. */
  setPersons(persons) {
    const ids = persons.map((p) => p.id);
    const chosen = this.person.value;
    if (chosen && !ids.includes(chosen)) ids.push(chosen);
    const labels = ids.map((id) => (persons.some((p) => p.id === id) ? id : `${id} (not tracked)`));
    const now = [...this.person.options].map((o) => o.text);
    if (ids.length && now.join('\n') === labels.join('\n')) return;
    const options = ids.map((id, i) => new Option(labels[i], id));
    if (!options.length) options.push(new Option('No persons tracked', ''));
    this.person.replaceChildren(...options);
    this.person.value = chosen || ids[0] || '';
    if (this.person.value !== chosen) this.changed();
  }

  /** The running task (status "task"): an approach task's person (and mode) is chosen once per task. */
  followTask(task) {
    if (!task || task.type !== 'approach' || task.id === this.followed) return;
    const id = task.person_id || (task.progress && task.progress.person_id);
    if (!id) return;
    this.followed = task.id;
    if (![...this.person.options].some((o) => o.value === id)) this.person.append(new Option(id, id));
    this.person.value = id;
    if (task.mode && [...this.mode.options].some((o) => o.value === task.mode)) this.mode.value = task.mode;
    this.changed();
  }

  show() {
    this.shown = true;
    this.toggle.checked = true;
    this.kick();
  }

  hide() {
    this.shown = false;
    this.toggle.checked = false;
    this.generation += 1;
    clearTimeout(this.timer);
    this.timer = null;
    this.plan = null;
    this.draw();
    $('approach-info').textContent = '';
  }

  /** Signed out: hidden, and no person chosen. */
  reset() {
    this.hide();
    this.followed = null;
    this.person.replaceChildren(new Option('No persons tracked', ''));
  }

  changed() {
    this.generation += 1;
    this.plan = null;
    this.draw();
    this.kick();
  }

  kick() {
    if (!this.shown) return;
    clearTimeout(this.timer);
    this.timer = null;
    if (this.busy) this.again = true;
    else this.fetch();
  }

  async fetch() {
    const id = this.person.value;
    if (!id) {
      $('approach-info').textContent = 'Choose a tracked person.';
      return;
    }
    const generation = this.generation;
    this.busy = true;
    try {
      const plan = await api.approachPlan(id, this.mode.value);
      if (generation === this.generation) {
        this.plan = plan;
        this.draw();
      }
    } catch (err) {
      if (generation === this.generation && err.status !== 401) {
        this.plan = null;
        this.draw();
        $('approach-info').textContent = `No cost field: ${err.message}`;
      }
    } finally {
      this.busy = false;
    }
    if (!this.shown) return;
    if (this.again) {
      this.again = false;
      this.fetch();
    } else {
      this.timer = setTimeout(() => this.fetch(), REFRESH_MS);
    }
  }

  draw() {
    const plan = this.plan;
    const legend = $('approach-legend');
    if (!plan) {
      legend.hidden = true;
      this.onField(null);
      return;
    }
    const term = this.term;
    const values = (plan.cells[term] || []).filter((v) => v != null);
    const min = values.length ? Math.min(...values) : 0;
    const max = values.length ? Math.max(...values) : 0;
    this.onField({ plan, term, min, max });
    legend.hidden = false;
    $('approach-term-name').textContent = term === 'c_vis' ? TERMS.c_vis : `${TERMS[term] || term} cost`;
    $('approach-min').textContent = values.length ? num(min) : '–';
    $('approach-max').textContent = values.length ? num(max) : '–';
    $('approach-unreached').hidden = values.length === plan.cells.x.length;
    const g = plan.goal;
    const where = g ? `goal x ${g.x.toFixed(2)}, y ${g.y.toFixed(2)}, ${deg(g.theta)}°`
      : `no goal (${plan.reason || 'none'})`;
    $('approach-info').textContent =
      `${plan.person_id} (${plan.posture}): ${plan.reachable} of ${plan.candidates} cells reachable, ` +
      `${plan.visible} with a view of the person; ${where}.`;
  }
}
