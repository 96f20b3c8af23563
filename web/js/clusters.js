// The critical contacts of a run (GET /runs/{id}/clusters): per snapshot, the contacts whose
// friction is fully mobilised (eta >= 1 - xi) and their clusters (critical contacts sharing a
// grain), as the avalanche's order parameter (Staron, Vilotte & Radjai, Phys. Rev. Lett. 89,
// 204302, 2002); the power law of their susceptibility towards theta_c, and the bursts of
// kinetic energy before it. As in figures.js every trace has a stable `uid`.

/* global Plotly */

import { COLORS, CLUSTER_COLORS, axis, baseLayout, draw } from './figures.js';
import { $, el, finite, formatValue } from './util.js';

const CLUSTER_FIGURES = ['fig-critical', 'fig-susceptibility'];

// The window's snapshots (below theta_c, every snapshot_every) filled, the survey's (over the
// whole tilt, every survey_every) open: the same symbols in both figures.
const symbols = (inWindow) => inWindow.map((w) => (w ? 'circle' : 'circle-open'));
const kind = (w) => (w ? 'window' : 'survey');

const energy = (v) => (finite(v) ? v.toExponential(2) : '—');
const degrees = (v) => (finite(v) ? `${v.toFixed(2)}°` : '—');

function precursorText(p, i) {
  const moved = Number.isInteger(p.grains_moved) ? String(p.grains_moved) : '— (no snapshots around it)';
  return `precursor ${i + 1}: θ = ${degrees(p.theta_start)} to ${degrees(p.theta_end)} (peak ${degrees(p.theta_peak)})` +
    `<br>peak E_k = ${energy(p.peak_energy)} m g D per grain` +
    `<br>energy released = ${energy(p.energy_released)} m g D per grain<br>grains moved: ${moved}`;
}

/**
 * One filled rectangle a precursor burst over the height of the fraction's axis [0, top]: a
 * trace, not a shape, for its hover text (Plotly shapes have none).
 */
function precursorTraces(precursors, top) {
  return precursors.filter((p) => finite(p.theta_start) && finite(p.theta_end)).map((p, i) => {
    // A burst of one step is as wide as a step; widened so that it stays visible.
    const end = Math.max(p.theta_end, p.theta_start + 0.02);
    return { uid: `critical-precursor-${i}`, type: 'scatter', mode: 'lines',
      x: [p.theta_start, end, end, p.theta_start, p.theta_start], y: [0, 0, top, top, 0], fill: 'toself', fillcolor: 'rgba(208,96,27,0.22)', line: { width: 0 },
      hoveron: 'fills', hoverinfo: 'text', text: precursorText(p, i), xaxis: 'x', yaxis: 'y',
      name: `precursor bursts (${precursors.length})`, legendgroup: 'precursors', showlegend: i === 0 };
  });
}

/** Figure A: the share of critical contacts and the size of the largest cluster against theta. */
export function drawCritical(div, clusters) {
  const s = clusters.snapshots;
  const top = Math.max(0.01, ...s.critical_fraction.filter(finite)) * 1.1;
  const hover = s.in_window.map((w, i) => `${kind(w)} snapshot, step ${s.step[i]}` +
    `<br>${s.critical[i]} of ${s.contacts[i]} contacts critical` +
    `<br>${s.clusters[i]} clusters; largest: ${s.largest_contacts[i]} contacts, ${s.largest_grains[i]} grains`);
  const data = [
    ...precursorTraces(clusters.precursors || [], top),
    { uid: 'critical-fraction', type: 'scatter', mode: 'lines+markers', x: s.theta, y: s.critical_fraction,
      name: 'share of critical contacts', text: hover, line: { color: COLORS.main, width: 1.5 },
      marker: { color: COLORS.main, size: 6, symbol: symbols(s.in_window) }, xaxis: 'x', yaxis: 'y',
      hovertemplate: 'θ = %{x:.2f}°<br>critical share = %{y:.4f}<br>%{text}<extra></extra>' },
    { uid: 'critical-largest', type: 'scatter', mode: 'lines+markers', x: s.theta, y: s.largest_contacts,
      name: 'largest cluster (contacts)', line: { color: CLUSTER_COLORS.largest, width: 1.5 },
      marker: { color: CLUSTER_COLORS.largest, size: 6, symbol: symbols(s.in_window) }, xaxis: 'x', yaxis: 'y2',
      hovertemplate: 'θ = %{x:.2f}°<br>largest cluster: %{y} contacts<extra></extra>' },
  ];
  const shapes = finite(clusters.theta_c) ? [{ type: 'line', xref: 'x', yref: 'paper', x0: clusters.theta_c, x1: clusters.theta_c,
    y0: 0, y1: 1, line: { color: COLORS.ref, width: 1.5, dash: 'dash' }, showlegend: true,
    name: `θc = ${clusters.theta_c.toFixed(2)}°` }] : [];
  const layout = baseLayout({
    margin: { l: 64, r: 64, t: 24, b: 52 },
    xaxis: axis('slope θ (°)'),
    yaxis: axis('share of critical contacts', { range: [0, top], mirror: false }),
    yaxis2: axis('largest cluster (contacts)', { overlaying: 'y', side: 'right', rangemode: 'tozero', showgrid: false,
      mirror: false }),
    shapes,
    height: 400,
  });
  return draw(div, data, layout);
}

/** The snapshots of Figure B: below theta_c with chi > 0, at theta_c - theta. */
function susceptibilityPoints(clusters) {
  const s = clusters.snapshots;
  const points = [];
  if (!finite(clusters.theta_c)) return points;
  s.theta.forEach((theta, i) => {
    if (theta < clusters.theta_c && s.susceptibility[i] > 0) {
      points.push({ distance: clusters.theta_c - theta, theta, chi: s.susceptibility[i],
        random: s.random_susceptibility ? s.random_susceptibility[i] : null, inWindow: s.in_window[i] });
    }
  });
  return points;
}

/** "exponent 0.85 ± 0.12 over [0.10, 4.90] degrees (12 points)". */
function fitText(fit) {
  return `exponent ${fit.exponent.toFixed(2)} ± ${fit.exponent_error.toFixed(2)} over ` +
    `[${fit.low.toFixed(2)}, ${fit.high.toFixed(2)}] degrees (${fit.points} points)`;
}

/** Figure B: chi against theta_c - theta on log-log axes, with the fitted power law over its range. */
export function drawSusceptibility(div, clusters, points) {
  const data = [
    { uid: 'susceptibility', type: 'scatter', mode: 'markers', x: points.map((p) => p.distance), y: points.map((p) => p.chi),
      customdata: points.map((p) => p.theta), text: points.map((p) => kind(p.inWindow)), name: 'χ = Σ s² / Σ s',
      marker: { color: COLORS.main, size: 7, symbol: symbols(points.map((p) => p.inWindow)) },
      hovertemplate: 'θ = %{customdata:.2f}° (%{text})<br>θc − θ = %{x:.3f}°<br>χ = %{y:.2f} contacts<extra></extra>' },
  ];
  // The reference without correlations: as many critical contacts placed at random (absent
  // from documents written before it).
  const random = points.filter((p) => finite(p.random) && p.random > 0);
  if (random.length > 0) {
    data.push({ uid: 'susceptibility-random', type: 'scatter', mode: 'lines', x: random.map((p) => p.distance),
      y: random.map((p) => p.random), name: 'χ of as many critical contacts placed at random',
      line: { color: COLORS.ref, width: 1.5, dash: 'dot' },
      hovertemplate: 'θc − θ = %{x:.3f}°<br>χ at random = %{y:.2f} contacts<extra></extra>' });
  }
  const fit = clusters.fit;
  if (fit) {
    // A power law is a straight line on these axes: its two ends suffice.
    const x = [fit.low, fit.high];
    data.push({ uid: 'susceptibility-fit', type: 'scatter', mode: 'lines', x, y: x.map((d) => fit.prefactor * d ** -fit.exponent),
      name: `χ ∝ (θc − θ)^−γ: ${fitText(fit)}`, line: { color: CLUSTER_COLORS.largest, width: 2 }, hoverinfo: 'name' });
  }
  const layout = baseLayout({
    margin: { l: 64, r: 18, t: 24, b: 52 },
    xaxis: axis('θc − θ (°)', { type: 'log' }),
    yaxis: axis('susceptibility χ (contacts)', { type: 'log' }),
    height: 400,
  });
  return draw(div, data, layout);
}

/** Why Figure B has no power law (or no points), or '' when it has one. */
function susceptibilityNote(clusters, points) {
  if (!finite(clusters.theta_c)) return 'No θc: the run did not avalanche, so χ has no distance to θc to be drawn against.';
  if (points.length === 0) return 'No snapshot below θc has a critical cluster (χ > 0): nothing to draw.';
  if (!clusters.fit) {
    const [low, high] = clusters.fit_range;
    const inRange = points.filter((p) => p.distance >= low && p.distance <= high).length;
    return `No power law fitted over the fit range [${formatValue(low)}, ${formatValue(high)}]° of θc − θ ` +
      `(${inRange} of these ${points.length} snapshots in it; the fit needs three).`;
  }
  return '';
}

function precursorRows(precursors) {
  return precursors.map((p, i) => el('tr', { 'data-testid': 'precursor-row' },
    el('td', { class: 'num', text: String(i + 1) }),
    el('td', { class: 'num', text: degrees(p.theta_start) }),
    el('td', { class: 'num', text: degrees(p.theta_peak) }),
    el('td', { class: 'num', text: degrees(p.theta_end) }),
    el('td', { class: 'num', text: energy(p.peak_energy) }),
    el('td', { class: 'num', text: energy(p.energy_released) }),
    el('td', { class: 'num', text: Number.isInteger(p.grains_moved) ? String(p.grains_moved) : '—',
      title: finite(p.snapshot_before) && finite(p.snapshot_after)
        ? `between the snapshots at θ = ${degrees(p.snapshot_before)} and ${degrees(p.snapshot_after)}`
        : 'no snapshots around the burst' })));
}

function settingsText(clusters) {
  const s = clusters.precursor_settings || {};
  return `A burst: E_k above ${formatValue(s.factor)} × its median over the preceding ${formatValue(s.baseline_window)}° ` +
    `and above ${formatValue(s.floor_energy)} m g D per grain, ended before θc; energies in m g D per free grain; ` +
    `a grain moved when its centre went farther than ${formatValue(s.moved_distance)} D between the snapshots around the burst.`;
}

function summaryText(clusters) {
  const s = clusters.snapshots;
  const window = s.in_window.filter(Boolean).length;
  const peak = finite(clusters.susceptibility_peak) ? ` Peak susceptibility χ = ${clusters.susceptibility_peak.toFixed(2)} ` +
    `contacts at θ = ${degrees(clusters.susceptibility_peak_theta)}.` : '';
  return `Critical: η ≥ 1 − ξ with ξ = ${formatValue(clusters.xi)} ` +
    `(tolerance ${formatValue(clusters.threshold_tolerance)}), ` +
    `contacts with the base ${clusters.includes_base_contacts ? 'included' : 'excluded'}; ${s.theta.length} snapshots ` +
    `(${window} in the window, ${s.theta.length - window} of the survey).${peak}`;
}

/** The section "Critical contacts" of the run view, from the run's /clusters document. */
export async function renderClusters(clusters) {
  $('#clusters-summary').textContent = summaryText(clusters);
  $('#clusters-figures').hidden = false;
  await drawCritical($('#fig-critical'), clusters);

  const points = susceptibilityPoints(clusters);
  const note = susceptibilityNote(clusters, points);
  const div = $('#fig-susceptibility');
  $('#susceptibility-note').textContent = note;
  $('#susceptibility-note').hidden = note === '';
  div.hidden = points.length === 0;
  if (div.hidden) purgeDiv(div);
  else await drawSusceptibility(div, clusters, points);

  const precursors = clusters.precursors || [];
  $('#precursors-settings').textContent = settingsText(clusters);
  $('#precursors-body').replaceChildren(...precursorRows(precursors));
  $('#precursors-table').hidden = precursors.length === 0;
  $('#precursors-empty').hidden = precursors.length > 0;
}

function purgeDiv(div) {
  if (div && div.data) Plotly.purge(div);
}

export function purgeClusters() {
  CLUSTER_FIGURES.forEach((id) => purgeDiv(document.getElementById(id)));
}
