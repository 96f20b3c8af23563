// The section "The bed before the tilt" of the run view, from the run's own resource: how the
// bed was made (run.params) and what it is (run.result.bed): its height and solid fraction,
// and its fabric, measured on the contacts and forces of one solver step of the bed at rest
// under gravity at theta = 0 (result.bed.fabric, null or absent when not measured, as for the
// runs made before it was): coordination, rattlers, the anisotropy and direction of all the
// contacts and of the strong ones, and the solid fraction layer by layer (its figure). As in
// figures.js every trace has a stable `uid`; each number's cell carries its raw value in
// data-value (data-testid bed-<key>).

/* global Plotly */

import { COLORS, axis, baseLayout, draw } from './figures.js';
import { $, el, finite, formatValue } from './util.js';

const PROTOCOLS = {
  lattice_drop: 'lattice drop (the grains dropped at once from a loose lattice just above the base)',
  rain: 'rain (grains entering one by one at random x, above the growing surface)',
  deposit: 'deposit (each grain at its lowest stable place on the surface, then settled)',
};

const num = (digits) => (v) => (finite(v) ? v.toFixed(digits) : '—');
const pct = (v) => (finite(v) ? `${(100 * v).toFixed(1)} %` : '—');
const deg = (v) => (finite(v) ? `${v >= 0 ? '+' : ''}${v.toFixed(1)}°` : '—');

/** How the bed was made, from the run's parameters: a sentence. */
export function preparationText(params) {
  const p = params || {};
  if (p.bed) return `An uploaded bed, ${p.bed} (POST /beds).`;
  // A run of a server without the parameter was prepared by the lattice drop, its only protocol.
  const protocol = p.preparation || 'lattice_drop';
  const rain = protocol === 'rain'
    ? `, ${formatValue(p.rain_intensity)} grains per D per √(D/g) from ${formatValue(p.rain_height)} D above the surface` : '';
  const friction = finite(p.preparation_friction) ? `, friction ${formatValue(p.preparation_friction)}` : '';
  return `Prepared by ${PROTOCOLS[protocol] || protocol}${rain}${friction}.`;
}

/** "a = 0.081 at +75.8° (270 contacts)" of a principal fabric ({anisotropy, direction, contacts}). */
function fabricText(principal) {
  if (!principal || !finite(principal.anisotropy)) return '—';
  return `a = ${principal.anisotropy.toFixed(3)} at ${deg(principal.direction)} (${principal.contacts} contacts)`;
}

/** Rows: [key, quantity, value, display]; the fabric's only when it was measured. */
export function bedRows(run) {
  const bed = (run.result && run.result.bed) || {};
  const fabric = bed.fabric;
  const rows = [
    ['free_grains', 'grains (free + base)', bed.free_grains,
      (v) => (finite(v) ? `${v} + ${bed.base_grains ?? '?'}` : '—')],
    ['height', 'height of the free surface', bed.height, (v) => (finite(v) ? `${v.toFixed(2)} D` : '—')],
    ['solid_fraction', 'solid fraction (band [2 D, height − 2 D])', bed.solid_fraction, num(3)],
    ['settle_steps', 'steps to rest', bed.settle_steps,
      (v) => (finite(v) ? `${v}${bed.settled === false ? ' (not settled)' : ''}` : '—')],
  ];
  if (!fabric) return rows;
  const rattlers = finite(fabric.rattler_fraction) && finite(bed.free_grains)
    ? ` (${Math.round(fabric.rattler_fraction * bed.free_grains)} grains)` : '';
  rows.push(
    ['coordination', 'coordination z (contacts per free grain)', fabric.coordination, num(2)],
    ['rattler_fraction', 'rattlers (fewer than 2 contacts)', fabric.rattler_fraction, (v) => `${pct(v)}${rattlers}`],
    ['anisotropy_all', 'fabric of all contacts', fabric.fabric_all && fabric.fabric_all.anisotropy,
      () => fabricText(fabric.fabric_all)],
    ['anisotropy_strong', 'fabric of the strong contacts (F/F_h > 1)', fabric.fabric_strong && fabric.fabric_strong.anisotropy,
      () => fabricText(fabric.fabric_strong)],
    ['sweeps', 'solver sweeps of the measurement', fabric.sweeps,
      (v) => (finite(v) ? `${v}${fabric.converged === false ? ' (not converged)' : ''}` : '—')],
  );
  return rows;
}

/** The solid fraction of each layer against its mid-height, and the bed's value over its band. */
export function drawSolidFractionProfile(div, bed) {
  const { solid_fraction_profile: profile, layer_thickness: thickness } = bed.fabric;
  const heights = profile.map((_, k) => (k + 0.5) * thickness);
  const data = [
    { uid: 'bed-profile', type: 'scatter', mode: 'lines+markers', x: profile, y: heights,
      name: `layers of ${formatValue(thickness)} D`, line: { color: COLORS.main, width: 1.5 }, marker: { size: 5 },
      hovertemplate: 'y = %{y:.1f} D<br>solid fraction %{x:.3f}<extra></extra>' },
  ];
  if (finite(bed.solid_fraction) && finite(bed.height) && bed.height > 4) {
    data.push({ uid: 'bed-solid-fraction', type: 'scatter', mode: 'lines', x: [bed.solid_fraction, bed.solid_fraction],
      y: [2, bed.height - 2], name: `the bed's, over [2 D, height − 2 D]: ${bed.solid_fraction.toFixed(3)}`,
      line: { color: COLORS.ref, width: 1.5, dash: 'dash' }, hoverinfo: 'name' });
  }
  // A fixed span around the 2D packings (hexagonal: 0.907), so that the scatter between layers
  // is not magnified into a structure, widened for a layer outside it.
  const measured = profile.filter(finite);
  const range = [Math.max(0, Math.min(0.6, ...measured) - 0.02), Math.max(0.92, ...measured) + 0.01];
  const layout = baseLayout({
    margin: { l: 64, r: 18, t: 24, b: 52 },
    xaxis: axis('solid fraction', { range }),
    yaxis: axis('height y / D', { rangemode: 'tozero' }),
    height: 340,
  });
  return draw(div, data, layout);
}

/** The section "The bed before the tilt" of a succeeded run. */
export async function renderBed(run) {
  const bed = (run.result && run.result.bed) || {};
  const fabric = bed.fabric;
  $('#bed-preparation').textContent = preparationText(run.params);
  $('#bed-body').replaceChildren(...bedRows(run).map(([key, quantity, value, format]) => el('tr', { 'data-key': key },
    el('th', { scope: 'row', text: quantity }),
    el('td', { class: 'num', 'data-testid': `bed-${key}`, 'data-value': finite(value) ? String(value) : null, text: format(value) }))));
  $('#bed-fabric-note').textContent = fabric
    ? `Contacts and forces of one solver step of the bed at rest under gravity at θ = 0, at the run's friction ` +
      `μ = ${formatValue(fabric.friction)}: ${fabric.contacts} contacts. a = 2 (λ1 − λ2) of the fabric tensor; its major ` +
      `direction anticlockwise from +x (±90°: vertical). Strong: F above the mean force F_h of its depth layer.`
    : 'The bed\'s fabric was not measured (a run made before the server measured it).';
  const figure = $('#figure-bed-profile');
  figure.hidden = !fabric || !Array.isArray(fabric.solid_fraction_profile);
  const div = $('#fig-bed-profile');
  if (figure.hidden) purgeBed();
  else await drawSolidFractionProfile(div, bed);
}

export function purgeBed() {
  const div = $('#fig-bed-profile');
  if (div && div.data) Plotly.purge(div);
}
