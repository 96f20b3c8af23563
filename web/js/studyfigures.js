// The figures of a study, drawn with Plotly from its summary (GET /studies/{id}/summary): θc and
// p_ξ(0) of each point (mean over its seeds, 95 % confidence interval as error bars, every single
// run beside) against the first varied field, and the mean curves p_ξ(ξ) and a_ξ(ξ) of every
// point overlaid; and, from a summary that has them, the exponent of the susceptibility of the
// critical contacts and its peak, like θc. As in figures.js every trace has a stable `uid` and
// each figure div exposes its traces as `document.getElementById(id).data`; a mean trace's
// `customdata` holds, for each of its markers, the index of its point in the summary's `points`.

/* global Plotly */

import { COLORS, axis, baseLayout, draw } from './figures.js';
import { finite, formatValue } from './util.js';

/** Colours of the points (and of the groups of points that share the other varied fields). */
export const PALETTE = ['#1f5fa8', '#d0601b', '#1a7f37', '#8e3ab5', '#b42318', '#0f8b8d', '#9a6700', '#5b6770',
  '#d6336c', '#3b5bdb'];

/** The study's quantities (summary.quantities): label, unit, and whether a fraction (shown in %). */
export const QUANTITIES = {
  theta_c: { label: 'θc', unit: '°', digits: 2 },
  p_xi_0: { label: 'p_ξ(0)', unit: '%', percent: true, digits: 1 },
  p_xi_005: { label: 'p_ξ(0.05)', unit: '%', percent: true, digits: 1 },
  a_0: { label: 'a_ξ(0)', digits: 3 },
  a_all: { label: 'a (all contacts)', digits: 3 },
  fabric_direction: { label: 'θ_Φ (all contacts)', unit: '°', digits: 1 },
  stress_direction: { label: 'stress direction', unit: '°', digits: 1 },
  weak_fraction_c005: { label: 'C_0.05 weak (F < F_h)', unit: '%', percent: true, digits: 1 },
  low_mobilisation: { label: 'low mobilisation', unit: '%', percent: true, digits: 1 },
  cluster_exponent: { label: 'exponent γ of χ', digits: 2, empty: 'no run with a fitted exponent yet' },
  susceptibility_peak: { label: 'peak χ (contacts)', digits: 2 },
  theta_stop: { label: 'θ stop (first avalanche)', unit: '°', digits: 2, empty: 'no run with cycles' },
  hysteresis: { label: 'θc − θ stop', unit: '°', digits: 2, empty: 'no run with cycles' },
};

/** The critical-contact quantities, which a summary of an older server lacks. */
export const CLUSTER_QUANTITIES = ['cluster_exponent', 'susceptibility_peak'];

/** Whether the summary aggregates the quantity (some point has statistics of it). */
export function hasQuantity(summary, quantity) {
  return (summary.points || []).some((p) => Boolean(p.stats && p.stats[quantity]));
}

export function quantityInfo(name) {
  return QUANTITIES[name] || { label: name, digits: 3 };
}

/** "friction=0.2, grains=300" over the given fields (those the point sets), or "all runs". */
export function pointLabel(point, axes) {
  const keys = Array.isArray(axes) ? axes : Object.keys(point || {});
  const parts = keys.filter((k) => point && point[k] !== undefined && point[k] !== null)
    .map((k) => `${k}=${formatValue(point[k])}`);
  return parts.length ? parts.join(', ') : 'all runs';
}

/**
 * How the points sit on the x axis. Numeric: every point has a number for the first varied
 * field; the points are grouped by the other varied fields (one trace a group) and sorted by x.
 * Otherwise (a field like sweep_order, or no varied field but the seed): one trace, the point
 * labels as categories.
 */
export function studyLayout(summary) {
  const axes = Array.isArray(summary.axes) ? summary.axes : [];
  const points = Array.isArray(summary.points) ? summary.points : [];
  const labels = points.map((p) => pointLabel(p.point, axes));
  const first = axes[0];
  const numeric = Boolean(first) && points.length > 0 && points.every((p) => p.point && finite(p.point[first]));
  if (!numeric) {
    return { numeric: false, field: first || null, labels,
      groups: [{ label: '', indices: points.map((_, i) => i), x: labels }] };
  }
  const rest = axes.slice(1);
  const groups = new Map();
  points.forEach((p, i) => {
    const key = JSON.stringify(rest.map((k) => (p.point[k] === undefined ? null : p.point[k])));
    if (!groups.has(key)) groups.set(key, { label: rest.length ? pointLabel(p.point, rest) : '', indices: [] });
    groups.get(key).indices.push(i);
  });
  const list = [...groups.values()];
  for (const group of list) {
    group.indices.sort((a, b) => points[a].point[first] - points[b].point[first]);
    group.x = group.indices.map((i) => points[i].point[first]);
  }
  return { numeric: true, field: first, labels, groups: list };
}

function statsOf(point, quantity) {
  return (point && point.stats && point.stats[quantity]) || {};
}

function formatStat(value, info, scale) {
  return finite(value) ? (value * scale).toFixed(info.digits) : '—';
}

/** "19.21 ± 0.48 ° (n = 3, 95 % CI [18.0, 20.4])" for a point's statistics of a quantity. */
export function statText(stats, quantity, { long = false } = {}) {
  const info = quantityInfo(quantity);
  const scale = info.percent ? 100 : 1;
  if (!stats || !finite(stats.mean)) return '—';
  const unit = info.unit ? (info.unit === '%' ? ' %' : info.unit) : '';
  let text = `${formatStat(stats.mean, info, scale)}${finite(stats.sd) ? ` ± ${formatStat(stats.sd, info, scale)}` : ''}${unit}`;
  if (long) {
    const ci = Array.isArray(stats.ci95) && finite(stats.ci95[0]) && finite(stats.ci95[1])
      ? `, 95 % CI [${formatStat(stats.ci95[0], info, scale)}, ${formatStat(stats.ci95[1], info, scale)}]` : '';
    text += ` (n = ${stats.n ?? '?'}${ci})`;
  }
  return text;
}

/** The mean of a quantity at each point, with its 95 % CI as asymmetric error bars (none when null). */
function meanTraces(summary, layout, quantity, uid) {
  const info = quantityInfo(quantity);
  const scale = info.percent ? 100 : 1;
  const points = summary.points || [];
  return layout.groups.map((group, g) => {
    const stats = group.indices.map((i) => statsOf(points[i], quantity));
    const ci = (s) => (finite(s.mean) && Array.isArray(s.ci95) && finite(s.ci95[0]) && finite(s.ci95[1]) ? s.ci95 : null);
    return {
      uid: g === 0 ? uid : `${uid}-${g}`,
      type: 'scatter',
      mode: layout.numeric ? 'lines+markers' : 'markers',
      x: group.x,
      y: stats.map((s) => (finite(s.mean) ? s.mean * scale : null)),
      // NaN, not null: Plotly draws a bar of length 0 for null.
      error_y: { type: 'data', symmetric: false, visible: true, thickness: 1.5, width: 5,
        array: stats.map((s) => (ci(s) ? (ci(s)[1] - s.mean) * scale : NaN)),
        arrayminus: stats.map((s) => (ci(s) ? (s.mean - ci(s)[0]) * scale : NaN)) },
      customdata: group.indices,
      text: group.indices.map((i) => `${layout.labels[i]}<br>${info.label} = ${statText(statsOf(points[i], quantity), quantity, { long: true })}`),
      name: layout.groups.length > 1 ? `${group.label}` : 'mean ± 95 % CI',
      marker: { color: PALETTE[g % PALETTE.length], size: 8 },
      line: { color: PALETTE[g % PALETTE.length], width: 1.5 },
      hovertemplate: '%{text}<extra></extra>',
    };
  });
}

/** Every succeeded run's value, at its point's x. */
function runTrace(summary, layout, quantity, uid) {
  const info = quantityInfo(quantity);
  const scale = info.percent ? 100 : 1;
  const axes = summary.axes || [];
  const x = [];
  const y = [];
  const text = [];
  for (const run of summary.runs || []) {
    const value = run[quantity];
    if (!finite(value) || !run.point) continue;
    const at = layout.numeric ? run.point[layout.field] : pointLabel(run.point, axes);
    if (layout.numeric && !finite(at)) continue;
    x.push(at);
    y.push(value * scale);
    text.push(`${run.id}${run.point.seed !== undefined ? ` (seed ${run.point.seed})` : ''}`);
  }
  return { uid, type: 'scatter', mode: 'markers', x, y, text, name: 'single runs',
    marker: { color: 'rgba(85,85,85,0.45)', size: 5, symbol: 'circle-open' },
    hovertemplate: `%{text}<br>${info.label} = %{y:.${info.digits}f}${info.unit ? ` ${info.unit}` : ''}<extra></extra>` };
}

function xAxis(layout) {
  if (!layout.numeric) {
    return axis(layout.field || 'point', { title: { text: layout.field ? 'point' : 'point (only the seed varies)' },
      type: 'category', automargin: true });
  }
  return axis(layout.field, { title: { text: layout.field }, type: 'linear' });
}

function emptyNote(summary, quantity) {
  const any = (summary.points || []).some((p) => finite(statsOf(p, quantity).mean));
  return any ? [] : [{ text: quantityInfo(quantity).empty || 'no finished run yet', xref: 'paper', yref: 'paper',
    x: 0.5, y: 0.5, showarrow: false, font: { color: COLORS.ref, size: 14 } }];
}

/** A quantity of the summary (theta_c, p_xi_0, ...) against the first varied field. */
export function drawStudyQuantity(div, summary, quantity, uid) {
  const info = quantityInfo(quantity);
  const layout = studyLayout(summary);
  const data = [runTrace(summary, layout, quantity, `${uid}-runs`), ...meanTraces(summary, layout, quantity, uid)];
  const plotLayout = baseLayout({
    margin: { l: 64, r: 18, t: 24, b: 56 },
    xaxis: xAxis(layout),
    yaxis: axis(info.label, { title: { text: `${info.label}${info.unit ? ` (${info.unit})` : ''}` } }),
    annotations: emptyNote(summary, quantity),
    height: 360,
  });
  return draw(div, data, plotLayout);
}

export const drawStudyThetaC = (div, summary) => drawStudyQuantity(div, summary, 'theta_c', 'study-theta-c');
export const drawStudyPxi0 = (div, summary) => drawStudyQuantity(div, summary, 'p_xi_0', 'study-p-xi-0');

/** One curve a point (its mean over the succeeded seeds), e.g. p_xi_mean or a_xi_mean. */
function curveTraces(summary, key, uid, symbol) {
  const layout = studyLayout(summary);
  const xi = summary.xi || [];
  const out = [];
  (summary.points || []).forEach((point, i) => {
    const y = point[key];
    if (!Array.isArray(y)) return;
    // The colour of the point's group, or one colour a point when there is one group.
    const g = layout.groups.findIndex((group) => group.indices.includes(i));
    const colour = PALETTE[(layout.groups.length > 1 ? g : i) % PALETTE.length];
    const dash = layout.groups.length > 1 ? ['solid', 'dot', 'dash', 'dashdot'][layout.groups[g].indices.indexOf(i) % 4] : 'solid';
    out.push({ uid: `${uid}-${i}`, type: 'scatter', mode: 'lines', x: xi, y, customdata: xi.map(() => i),
      name: `${layout.labels[i]} (${point.succeeded ?? '?'} run${point.succeeded === 1 ? '' : 's'})`,
      line: { color: colour, width: 2, dash },
      hovertemplate: `${layout.labels[i]}<br>ξ = %{x:.2f}<br>${symbol} = %{y:.4f}<extra></extra>` });
  });
  return out;
}

export function drawStudyPxi(div, summary) {
  const data = curveTraces(summary, 'p_xi_mean', 'study-pxi', 'p_ξ');
  data.push({ uid: 'study-pxi-uniform', type: 'scatter', mode: 'lines', x: [0, 1], y: [0, 1], name: 'uniform η (p_ξ = ξ)',
    line: { color: COLORS.ref, width: 1, dash: 'dash' }, hoverinfo: 'skip' });
  const layout = baseLayout({
    margin: { l: 64, r: 18, t: 24, b: 52 },
    xaxis: axis('ξ', { title: { text: 'ξ' }, range: [0, 1] }),
    yaxis: axis('p_ξ', { title: { text: 'p_ξ = N_ξ / N_c (mean over seeds)' }, range: [0, 1.02] }),
    height: 380,
  });
  return draw(div, data, layout);
}

export function drawStudyAxi(div, summary) {
  const data = curveTraces(summary, 'a_xi_mean', 'study-axi', 'a_ξ');
  const layout = baseLayout({
    margin: { l: 64, r: 18, t: 24, b: 52 },
    xaxis: axis('ξ', { title: { text: 'ξ' }, range: [0, 1] }),
    yaxis: axis('a_ξ', { title: { text: 'a_ξ = 2 (λ1 − λ2) (mean over seeds)' }, rangemode: 'tozero' }),
    annotations: data.length ? [] : [{ text: 'no finished run yet', xref: 'paper', yref: 'paper', x: 0.5, y: 0.5,
      showarrow: false, font: { color: COLORS.ref, size: 14 } }],
    height: 380,
  });
  return draw(div, data, layout);
}

/** h(theta) of a fit of the summary's depth_law ({theta_1, theta_2, a}), in D. */
export function depthLaw(fit, theta) {
  const t = Math.tan((theta * Math.PI) / 180);
  const t1 = Math.tan((fit.theta_1 * Math.PI) / 180);
  const t2 = Math.tan((fit.theta_2 * Math.PI) / 180);
  return (fit.a * (t2 - t)) / (t - t1);
}

/** The slopes of a fit's curve: from just above theta_1 (where h is 12 times the deepest point) to theta_2. */
export function depthLawThetas(fit, deepest) {
  const thetas = [];
  const steps = 60;
  for (let k = 0; k <= steps; k += 1) {
    const theta = fit.theta_1 + ((fit.theta_2 - fit.theta_1) * k) / steps;
    if (theta > fit.theta_1 && depthLaw(fit, theta) <= 12 * deepest) thetas.push(theta);
  }
  return thetas;
}

/**
 * A study over height: each point's mean theta_c (the start) and mean theta_stop against its
 * height, with their standard deviations, and the fits of the depth law to them
 * (summary.depth_law.start and .stop).
 */
export function drawStudyDepthLaw(div, summary) {
  const points = (summary.points || []).filter((p) => p.point && finite(p.point.height));
  const deepest = Math.max(1, ...points.map((p) => p.point.height));
  const data = [];
  for (const [which, quantity, color, label] of [['start', 'theta_c', COLORS.main, 'θ start (θc)'],
    ['stop', 'theta_stop', COLORS.overlay, 'θ stop']]) {
    const shown = points.filter((p) => finite(statsOf(p, quantity).mean));
    data.push({ uid: `study-depth-${which}`, type: 'scatter', mode: 'markers', name: `${label}, mean ± sd`,
      x: shown.map((p) => statsOf(p, quantity).mean), y: shown.map((p) => p.point.height),
      error_x: { type: 'data', visible: true, thickness: 1.5, width: 4,
        array: shown.map((p) => (finite(statsOf(p, quantity).sd) ? statsOf(p, quantity).sd : NaN)) },
      marker: { color, size: 8 } });
    const fit = summary.depth_law && summary.depth_law[which];
    if (!fit) continue;
    const thetas = depthLawThetas(fit, deepest);
    data.push({ uid: `study-depth-${which}-fit`, type: 'scatter', mode: 'lines', x: thetas,
      y: thetas.map((theta) => depthLaw(fit, theta)), line: { color, width: 1.5, dash: 'dash' },
      name: `fit: θ1 = ${fit.theta_1.toFixed(2)}°, θ2 = ${fit.theta_2.toFixed(2)}°, A = ${fit.a.toFixed(2)}` });
  }
  const layout = baseLayout({
    margin: { l: 64, r: 18, t: 24, b: 52 },
    xaxis: axis('θ', { title: { text: 'slope θ (degrees)' } }),
    yaxis: axis('height', { title: { text: 'bed height H / D' }, type: 'log' }),
    height: 380,
  });
  return draw(div, data, layout);
}

/** Figure (and trace uid) of each critical-contact quantity, shown only when the summary has it. */
const CLUSTER_UIDS = { cluster_exponent: 'study-cluster-exponent', susceptibility_peak: 'study-susceptibility-peak' };

export const STUDY_FIGURES = ['fig-study-theta-c', 'fig-study-p-xi-0', 'fig-study-pxi', 'fig-study-axi',
  'fig-study-depth-law', ...Object.values(CLUSTER_UIDS).map((uid) => `fig-${uid}`)];

export function drawStudyFigures(summary) {
  const fig = (id) => document.getElementById(id);
  const optional = CLUSTER_QUANTITIES.map((quantity) => {
    const uid = CLUSTER_UIDS[quantity];
    const present = hasQuantity(summary, quantity);
    fig(`figure-${uid}`).hidden = !present;
    return present ? drawStudyQuantity(fig(`fig-${uid}`), summary, quantity, uid) : null;
  });
  const depth = Boolean(summary.depth_law);
  fig('figure-study-depth-law').hidden = !depth;
  return Promise.all([
    depth ? drawStudyDepthLaw(fig('fig-study-depth-law'), summary) : null,
    drawStudyThetaC(fig('fig-study-theta-c'), summary),
    drawStudyPxi0(fig('fig-study-p-xi-0'), summary),
    drawStudyPxi(fig('fig-study-pxi'), summary),
    drawStudyAxi(fig('fig-study-axi'), summary),
    ...optional,
  ]);
}

export function purgeStudyFigures() {
  for (const id of STUDY_FIGURES) {
    const div = document.getElementById(id);
    if (div && div.data) Plotly.purge(div);
  }
}
