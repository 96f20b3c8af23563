// The section "Avalanches to their arrest" of the run view, for a run with cycles: the run's
// GET /runs/{id}/avalanches document beside its series. The hysteresis loop (the kinetic
// energy per grain against θ: rising to each onset, then the flow until it stops, one pair of
// traces per avalanche), the velocity profiles v_x(y) at each avalanche's peak, and a table of
// the avalanches. As in figures.js every trace has a stable `uid`; each number's cell carries
// its raw value in data-value (data-testid avalanche-<index>-<key>).

/* global Plotly */

import { COLORS, axis, baseLayout, draw } from './figures.js';
import { $, el, finite } from './util.js';

const PALETTE = [COLORS.main, COLORS.overlay, '#2e8b57', '#8a3ffc', '#b8860b', '#c0262d'];
const color = (k) => PALETTE[k % PALETTE.length];

const fixed = (digits, unit = '') => (v) => (finite(v) ? `${v.toFixed(digits)}${unit}` : '—');

/** Table rows: [key, header, format]. */
export const AVALANCHE_COLUMNS = [
  ['theta_start', 'θ start', fixed(2, '°')],
  ['theta_stop', 'θ stop', fixed(2, '°')],
  ['hysteresis', 'θ start − θ stop', fixed(2, '°')],
  ['duration', 'duration (√(D/g))', fixed(1)],
  ['peak_energy', 'peak E_k (m g D)', (v) => (finite(v) ? v.toExponential(2) : '—')],
  ['energy_released', 'released (m g D)', (v) => (finite(v) ? v.toPrecision(3) : '—')],
  ['mobilised', 'grains moved > 1 D', (v) => (finite(v) ? String(v) : '—')],
  ['flowing_depth', 'flowing depth (D)', fixed(1)],
  ['rest_theta', 'θ at rest', fixed(2, '°')],
];

/**
 * The series split by avalanche: for avalanche k, `up` holds the points after the previous
 * avalanche's stop up to k's start, `down` those from k's start to its stop.
 */
export function cycleSegments(series, avalanches) {
  const segments = [];
  let from = -Infinity;
  for (const a of avalanches) {
    const up = { theta: [], energy: [] };
    const down = { theta: [], energy: [] };
    series.step.forEach((step, i) => {
      const target = step > from && step <= a.start_step ? up : (step > a.start_step && step <= a.stop_step ? down : null);
      if (!target) return;
      target.theta.push(series.theta[i]);
      target.energy.push(series.kinetic_energy[i] > 0 ? series.kinetic_energy[i] : null);
    });
    segments.push({ up, down });
    from = a.stop_step;
  }
  return segments;
}

export function drawHysteresis(div, series, doc) {
  const data = [];
  cycleSegments(series, doc.avalanches).forEach(({ up, down }, k) => {
    data.push(
      { uid: `hysteresis-up-${k}`, type: 'scatter', mode: 'lines', x: up.theta, y: up.energy,
        name: `avalanche ${k + 1}: tilt up`, line: { color: color(k), width: 1, dash: 'dot' } },
      { uid: `hysteresis-down-${k}`, type: 'scatter', mode: 'lines', x: down.theta, y: down.energy,
        name: `avalanche ${k + 1}: flow to its stop`, line: { color: color(k), width: 1.8 } },
    );
  });
  const shapes = doc.avalanches.flatMap((a, k) => [a.theta_start, a.theta_stop].map((x, j) => ({
    type: 'line', xref: 'x', yref: 'paper', x0: x, x1: x, y0: 0, y1: 1,
    line: { color: color(k), width: 1, dash: j === 0 ? 'dash' : 'dashdot' } })));
  const layout = baseLayout({
    margin: { l: 70, r: 18, t: 24, b: 52 },
    xaxis: axis('slope θ (degrees)'),
    yaxis: axis('kinetic energy per grain (m g D)', { type: 'log', exponentformat: 'power' }),
    shapes,
    height: 380,
  });
  return draw(div, data, layout);
}

export function drawProfiles(div, doc) {
  const data = doc.avalanches.map((a, k) => ({
    uid: `profile-peak-${k}`, type: 'scatter', mode: 'lines+markers', x: a.peak_profile.vx, y: a.peak_profile.y,
    name: `avalanche ${k + 1} at its peak (t = ${a.peak_profile.time.toFixed(1)} √(D/g))`,
    line: { color: color(k), width: 1.5 }, marker: { size: 4 } }));
  const layout = baseLayout({
    margin: { l: 64, r: 18, t: 24, b: 52 },
    xaxis: axis('mean v_x of the 1 D slab (√(g D))'),
    yaxis: axis('height y / D', { rangemode: 'tozero' }),
    height: 380,
  });
  return draw(div, data, layout);
}

export function purgeAvalanches() {
  for (const id of ['fig-hysteresis', 'fig-profiles']) {
    const div = document.getElementById(id);
    if (div && div.data) Plotly.purge(div);
  }
}

const END_TEXT = {
  cycles: 'the last avalanche came to rest',
  arrest_time_max: 'an avalanche was still moving at arrest_time_max',
  theta_max: 'the slope reached theta_max without another avalanche',
};

/** The section, for a run with cycles; hidden otherwise. `load` gives the avalanches document. */
export async function renderAvalanches(run, series, load) {
  const section = $('#avalanches-section');
  const cycles = (run.params && run.params.cycles) || 0;
  section.hidden = cycles === 0;
  if (section.hidden) {
    purgeAvalanches();
    return;
  }
  const doc = await load();
  const count = doc.avalanches.length;
  $('#avalanches-summary').textContent = `${count} of ${cycles} avalanche${cycles > 1 ? 's' : ''} followed to their arrest; ` +
    `the run ended because ${END_TEXT[doc.end] || doc.end}. θ start: where the energy per grain rose above the ` +
    `onset energy; θ stop: where it fell below it to stay below for the onset's persistence time.`;
  $('#avalanches-body').replaceChildren(...doc.avalanches.map((a) => el('tr', {},
    el('th', { scope: 'row', text: String(a.index + 1) }),
    ...AVALANCHE_COLUMNS.map(([key, , format]) => el('td', {
      class: 'num', 'data-testid': `avalanche-${a.index}-${key}`,
      'data-value': finite(a[key]) ? String(a[key]) : null, text: format(a[key]) })))));
  await Promise.all([drawHysteresis($('#fig-hysteresis'), series, doc), drawProfiles($('#fig-profiles'), doc)]);
}
