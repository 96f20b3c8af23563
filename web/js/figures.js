// The six figures of Staron & Radjai (2005), drawn with Plotly from one run's own data
// (GET /runs/{id}/texture, /series, /network), optionally with a second run overlaid on
// figures 1, 2, 4 and 5; the network's contacts coloured by force or by critical cluster.
// Every trace has a stable `uid` so that a test can find it in the figure div's `data`
// property (e.g. document.getElementById('fig-pxi').data).

/* global Plotly */

export const COLORS = { main: '#1f5fa8', overlay: '#d0601b', ref: '#555', window: 'rgba(31,95,168,0.10)' };

const CONFIG = { responsive: true, displaylogo: false, modeBarButtonsToRemove: ['select2d', 'lasso2d'] };

const FONT = { family: 'system-ui, -apple-system, "Segoe UI", Roboto, sans-serif', size: 12, color: '#222' };

export function baseLayout(extra) {
  return {
    font: FONT,
    margin: { l: 64, r: 18, t: 36, b: 52 },
    paper_bgcolor: '#fff',
    plot_bgcolor: '#fff',
    legend: { orientation: 'h', x: 0, y: 1.02, yanchor: 'bottom', bgcolor: 'rgba(255,255,255,0.7)' },
    hovermode: 'closest',
    ...extra,
  };
}

export function axis(title, extra) {
  return {
    // Plotly 3 takes the title as an object only (a bare string is ignored).
    title: { text: title },
    showline: true, linecolor: '#444', mirror: true, ticks: 'outside',
    gridcolor: '#eceff3', zeroline: false,
    ...extra,
  };
}

const label = (run, fallback) => (run && (run.name || run.id)) || fallback;
/** ' — <run name>' when two runs share the axes, else nothing (the view's title names the run). */
const tag = (run, overlaid) => (overlaid ? ` — ${label(run, 'run')}` : '');
const finite = (v) => typeof v === 'number' && Number.isFinite(v);

export function draw(div, data, layout) {
  // Plotly.react keeps the div's `data`/`layout` properties, which the e2e test reads.
  return Plotly.react(div, data, layout, CONFIG);
}

// --- Fig. 1: <eta> and E_k versus theta -------------------------------------------------------

function seriesTraces(series, run, color, suffix, dash, overlaid) {
  const name = tag(run, overlaid);
  const energy = series.kinetic_energy.map((e) => (finite(e) && e > 0 ? e : null));
  return [
    { uid: `series-eta${suffix}`, type: 'scatter', mode: 'lines', x: series.theta, y: series.mean_eta,
      name: `⟨η⟩${name}`, line: { color, width: 1.5, dash }, xaxis: 'x', yaxis: 'y',
      hovertemplate: 'θ = %{x:.3f}°<br>⟨η⟩ = %{y:.4f}<extra></extra>' },
    { uid: `series-energy${suffix}`, type: 'scatter', mode: 'lines', x: series.theta, y: energy,
      name: `E_k / (m g D)${name}`, line: { color, width: 1, dash }, opacity: 0.85,
      xaxis: 'x', yaxis: 'y2',
      hovertemplate: 'θ = %{x:.3f}°<br>E_k = %{y:.3e} m g D<extra></extra>' },
  ];
}

function thetaCShapes(texture, color, withWindow, legendName) {
  const shapes = [];
  if (!texture || !finite(texture.theta_c)) return shapes;
  const window = Array.isArray(texture.window) ? texture.window : [];
  if (withWindow && finite(window[0]) && finite(window[1])) {
    shapes.push({ type: 'rect', xref: 'x', yref: 'paper', x0: window[0], x1: window[1], y0: 0, y1: 1,
      fillcolor: COLORS.window, line: { width: 0 }, layer: 'below',
      showlegend: true, name: `window [θc − Δθ, θc] = [${window[0].toFixed(2)}°, ${window[1].toFixed(2)}°]` });
  }
  shapes.push({ type: 'line', xref: 'x', yref: 'paper', x0: texture.theta_c, x1: texture.theta_c, y0: 0, y1: 1,
    line: { color, width: 1.5, dash: withWindow ? 'solid' : 'dash' },
    showlegend: true, name: `${legendName}θc = ${texture.theta_c.toFixed(2)}°` });
  return shapes;
}

// The precursors of the run's result: episodes of motion that died before the avalanche.
export function precursorShapes(run) {
  const precursors = (run && run.result && Array.isArray(run.result.precursors)) ? run.result.precursors : [];
  return precursors.filter((p) => finite(p.theta_start) && finite(p.theta_end)).map((p, i) => ({
    type: 'rect', xref: 'x', yref: 'paper', x0: p.theta_start, x1: Math.max(p.theta_end, p.theta_start + 0.02),
    y0: 0, y1: 0.44, fillcolor: 'rgba(208,96,27,0.25)', line: { width: 0 }, layer: 'below',
    showlegend: i === 0, name: `precursors (${precursors.length}): E_k above onset_energy, then back`,
  }));
}

export function drawSeries(div, main, overlay) {
  const data = seriesTraces(main.series, main.run, COLORS.main, '', 'solid', Boolean(overlay));
  const shapes = [...thetaCShapes(main.texture, COLORS.main, true, ''), ...precursorShapes(main.run)];
  if (overlay) {
    data.push(...seriesTraces(overlay.series, overlay.run, COLORS.overlay, '-overlay', 'dot', true));
    shapes.push(...thetaCShapes(overlay.texture, COLORS.overlay, false, `${label(overlay.run)}: `));
  }
  const layout = baseLayout({
    margin: { l: 70, r: 18, t: 24, b: 52 },
    xaxis: axis('slope θ (°)', { anchor: 'y2' }),
    yaxis: axis('⟨η⟩ over contacts', { domain: [0.54, 1] }),
    yaxis2: axis('E_k / (m g D)', { domain: [0, 0.44], type: 'log', exponentformat: 'power' }),
    shapes,
    height: 460,
  });
  return draw(div, data, layout);
}

// --- Fig. 2: p_xi ------------------------------------------------------------------------------

export function drawPxi(div, main, overlay) {
  const t = main.texture;
  const data = [
    { uid: 'pxi', type: 'scatter', mode: 'lines+markers', x: t.xi, y: t.p_xi, name: `p_ξ${tag(main.run, Boolean(overlay))}`,
      line: { color: COLORS.main, width: 2 }, marker: { size: 3 },
      hovertemplate: 'ξ = %{x:.2f}<br>p_ξ = %{y:.4f}<extra></extra>' },
    { uid: 'pxi-uniform', type: 'scatter', mode: 'lines', x: [0, 1], y: [0, 1], name: 'uniform η (p_ξ = ξ)',
      line: { color: COLORS.ref, width: 1, dash: 'dash' }, hoverinfo: 'skip' },
  ];
  if (overlay) {
    data.push({ uid: 'pxi-overlay', type: 'scatter', mode: 'lines', x: overlay.texture.xi, y: overlay.texture.p_xi,
      name: `p_ξ${tag(overlay.run, true)}`, line: { color: COLORS.overlay, width: 2, dash: 'dot' },
      hovertemplate: 'ξ = %{x:.2f}<br>p_ξ = %{y:.4f}<extra></extra>' });
  }
  const layout = baseLayout({
    margin: { l: 64, r: 18, t: 24, b: 52 },
    xaxis: axis('ξ', { range: [0, 1] }),
    yaxis: axis('p_ξ = N_ξ / N_c', { range: [0, 1.02] }),
    height: 380,
  });
  return draw(div, data, layout);
}

// --- Fig. 3: polar map of eta_phi ------------------------------------------------------------------

/** eta_phi over (-90, 90], mirrored to the full circle (directions are axial). */
export function mirroredPolar(polar) {
  const phi = polar.phi || [];
  const eta = polar.eta || [];
  const count = polar.count || [];
  const width = phi.length > 1 ? Math.abs(phi[1] - phi[0]) : 180 / Math.max(1, phi.length);
  return {
    theta: [...phi, ...phi.map((p) => p + 180)],
    r: [...eta, ...eta],
    count: [...count, ...count],
    width,
  };
}

function directionLine(uid, angle, radius, name, color, dash) {
  return { uid, type: 'scatterpolar', mode: 'lines', r: [radius, 0, radius], theta: [angle, angle, angle + 180],
    name, line: { color, width: 2, dash }, hoverinfo: 'name' };
}

export function drawPolar(div, main) {
  const t = main.texture;
  const m = mirroredPolar(t.eta_polar || {});
  const rmax = Math.max(0.05, ...m.r.filter(finite)) * 1.08;
  const data = [
    { uid: 'polar', type: 'barpolar', r: m.r, theta: m.theta, width: m.width, name: 'η_φ',
      customdata: m.count, marker: { color: m.r, colorscale: 'Blues', cmin: 0, cmax: rmax, line: { color: '#fff', width: 0.5 } },
      hovertemplate: 'φ = %{theta}°<br>η_φ = %{r:.3f}<br>contacts: %{customdata}<extra></extra>' },
  ];
  if (finite(t.gravity_direction)) {
    data.push(directionLine('polar-gravity', t.gravity_direction, rmax,
      `gravity (${t.gravity_direction.toFixed(1)}°)`, '#111', 'dash'));
  }
  if (finite(t.stress_direction)) {
    data.push(directionLine('polar-stress', t.stress_direction, rmax,
      `major stress (${t.stress_direction.toFixed(1)}°)`, '#b22222', 'dot'));
  }
  const layout = baseLayout({
    margin: { l: 40, r: 40, t: 40, b: 30 },
    polar: {
      angularaxis: { rotation: 0, direction: 'counterclockwise', thetaunit: 'degrees', ticksuffix: '°', dtick: 30 },
      radialaxis: { range: [0, rmax], angle: 100, tickangle: 100, tickfont: { size: 10 } },
      bargap: 0.02,
    },
    height: 420,
  });
  return draw(div, data, layout);
}

// --- Fig. 4: a_xi and theta_Phi^xi ---------------------------------------------------------------

function fabricTraces(texture, run, color, suffix, dash, overlaid) {
  const name = tag(run, overlaid);
  const out = [
    { uid: `fabric-anisotropy${suffix}`, type: 'scatter', mode: 'lines', x: texture.xi, y: texture.fabric.anisotropy,
      name: `a_ξ${name}`, line: { color, width: 2, dash }, xaxis: 'x', yaxis: 'y',
      hovertemplate: 'ξ = %{x:.2f}<br>a_ξ = %{y:.3f}<extra></extra>' },
    { uid: `fabric-direction${suffix}`, type: 'scatter', mode: 'lines+markers', x: texture.xi, y: texture.fabric.direction,
      name: `θ_Φ^ξ${name}`, line: { color, width: 1.5, dash }, marker: { size: 3 }, xaxis: 'x', yaxis: 'y2',
      hovertemplate: 'ξ = %{x:.2f}<br>θ_Φ = %{y:.1f}°<extra></extra>' },
  ];
  const all = texture.fabric_all && texture.fabric_all.anisotropy;
  if (finite(all)) {
    out.push({ uid: `fabric-all${suffix}`, type: 'scatter', mode: 'lines', x: [0, 1], y: [all, all],
      name: `a of all contacts${name}`, line: { color, width: 1, dash: 'dashdot' }, xaxis: 'x', yaxis: 'y',
      hoverinfo: 'name+y' });
  }
  if (finite(texture.stress_direction)) {
    out.push({ uid: `fabric-stress${suffix}`, type: 'scatter', mode: 'lines', x: [0, 1],
      y: [texture.stress_direction, texture.stress_direction],
      name: `major stress direction (${texture.stress_direction.toFixed(1)}°)${name}`,
      line: { color: suffix ? COLORS.overlay : '#b22222', width: 1.5, dash: 'dash' }, xaxis: 'x', yaxis: 'y2',
      hoverinfo: 'name' });
  }
  return out;
}

export function drawFabric(div, main, overlay) {
  const data = fabricTraces(main.texture, main.run, COLORS.main, '', 'solid', Boolean(overlay));
  if (overlay) data.push(...fabricTraces(overlay.texture, overlay.run, COLORS.overlay, '-overlay', 'dot', true));
  const layout = baseLayout({
    margin: { l: 70, r: 18, t: 24, b: 52 },
    xaxis: axis('ξ', { anchor: 'y2', range: [0, 1] }),
    yaxis: axis('a_ξ = 2 (λ1 − λ2)', { domain: [0.54, 1], rangemode: 'tozero' }),
    yaxis2: axis('θ_Φ^ξ (°, anticlockwise from +x)', { domain: [0, 0.44], range: [-90, 90], dtick: 30 }),
    height: overlay ? 560 : 480,
  });
  return draw(div, data, layout);
}

// --- Fig. 5: F^xi and the PDF of F/F_h over C_0.05 -------------------------------------------------

function pdfBars(pdf, run, color, suffix, overlaid) {
  const edges = pdf.edges || [];
  const x = [];
  const width = [];
  for (let i = 0; i + 1 < edges.length; i += 1) {
    x.push((edges[i] + edges[i + 1]) / 2);
    width.push(edges[i + 1] - edges[i]);
  }
  return { uid: `force-pdf${suffix}`, type: 'bar', x, y: pdf.density, width, xaxis: 'x2', yaxis: 'y2',
    name: `P_${pdf.xi ?? 0.05}(F/F_h)${tag(run, overlaid)}`, marker: { color, line: { color: '#fff', width: 0.5 } },
    opacity: suffix ? 0.55 : 0.8,
    hovertemplate: 'F/F_h = %{x:.2f}<br>density = %{y:.3f}<extra></extra>' };
}

export function drawForce(div, main, overlay) {
  const t = main.texture;
  const data = [
    { uid: 'force-xi', type: 'scatter', mode: 'lines', x: t.xi, y: t.mean_force, name: `F^ξ${tag(main.run, Boolean(overlay))}`,
      line: { color: COLORS.main, width: 2 }, xaxis: 'x', yaxis: 'y',
      hovertemplate: 'ξ = %{x:.2f}<br>F^ξ = %{y:.3f}<extra></extra>' },
    { uid: 'force-ref', type: 'scatter', mode: 'lines', x: [0, 1], y: [1, 1], name: 'F = F_h',
      line: { color: COLORS.ref, width: 1, dash: 'dash' }, xaxis: 'x', yaxis: 'y', hoverinfo: 'skip' },
    pdfBars(t.force_pdf || {}, main.run, COLORS.main, '', Boolean(overlay)),
  ];
  if (overlay) {
    data.push({ uid: 'force-xi-overlay', type: 'scatter', mode: 'lines', x: overlay.texture.xi, y: overlay.texture.mean_force,
      name: `F^ξ${tag(overlay.run, true)}`, line: { color: COLORS.overlay, width: 2, dash: 'dot' }, xaxis: 'x', yaxis: 'y',
      hovertemplate: 'ξ = %{x:.2f}<br>F^ξ = %{y:.3f}<extra></extra>' });
    data.push(pdfBars(overlay.texture.force_pdf || {}, overlay.run, COLORS.overlay, '-overlay', true));
  }
  const layout = baseLayout({
    margin: { l: 64, r: 18, t: 24, b: 52 },
    barmode: 'overlay',
    xaxis: axis('ξ', { domain: [0, 0.45], range: [0, 1] }),
    yaxis: axis('F^ξ = ⟨F / F_h⟩ over C_ξ', { rangemode: 'tozero' }),
    xaxis2: axis('F / F_h', { domain: [0.56, 1], anchor: 'y2', rangemode: 'tozero' }),
    yaxis2: axis('probability density', { anchor: 'x2', rangemode: 'tozero' }),
    height: 400,
  });
  return draw(div, data, layout);
}

// --- Fig. 6: network snapshot --------------------------------------------------------------------

function webglAvailable() {
  try {
    const canvas = document.createElement('canvas');
    return Boolean(canvas.getContext('webgl') || canvas.getContext('experimental-webgl'));
  } catch {
    return false;
  }
}

/** Force classes of the chains (F/F_h > 1): [low, high) and the line width in px per unit force. */
const FORCE_CLASSES = [[1, 1.5], [1.5, 2], [2, 3], [3, 4], [4, 6], [6, Infinity]];
const WIDTH_PER_FORCE = 1.1;

/**
 * Calls visit(k, add) for each contact k between two grains of the snapshot; add(target)
 * appends its segment to target.x/y, with null separators. A contact across the periodic seam
 * is drawn by the minimum image from each of its two grains.
 */
function forEachSegment(network, visit) {
  const { x, y } = network.grains;
  const { a, b } = network.contacts;
  const w = network.width;
  for (let k = 0; k < a.length; k += 1) {
    const i = a[k];
    const j = b[k];
    if (!(i >= 0 && j >= 0 && i < x.length && j < x.length)) continue;
    visit(k, (target) => {
      let dx = x[j] - x[i];
      const dy = y[j] - y[i];
      const wraps = finite(w) && w > 0 && Math.abs(dx) > w / 2;
      if (wraps) dx -= w * Math.round(dx / w);
      target.x.push(x[i], x[i] + dx, null);
      target.y.push(y[i], y[i] + dy, null);
      if (wraps) {  // the other half, on the far side of the seam
        target.x.push(x[j] - dx, x[j], null);
        target.y.push(y[j] - dy, y[j], null);
      }
    });
  }
}

/** Segments of the force chains, one trace per class, and of the contacts with eta >= 0.95. */
export function networkSegments(network) {
  const { force, eta } = network.contacts;
  const classes = FORCE_CLASSES.map(() => ({ x: [], y: [] }));
  const mobilised = { x: [], y: [] };
  forEachSegment(network, (k, add) => {
    const f = force[k];
    if (finite(eta[k]) && eta[k] >= 0.95) add(mobilised);
    if (finite(f) && f > 1) add(classes[FORCE_CLASSES.findIndex(([lo, hi]) => f >= lo && f < hi)]);
  });
  return { classes, mobilised };
}

/**
 * Segments of the critical contacts by cluster (network.contacts.cluster: 0 the largest
 * cluster, 1 the next, ..., -1 not critical): the largest, the other clusters, the rest; with
 * the number of contacts of each and the number of clusters.
 */
export function clusterSegments(network) {
  const cluster = network.contacts.cluster;
  const groups = { largest: { x: [], y: [], contacts: 0 }, others: { x: [], y: [], contacts: 0 },
    rest: { x: [], y: [], contacts: 0 } };
  forEachSegment(network, (k, add) => {
    const c = cluster[k];
    const group = c === 0 ? groups.largest : c > 0 ? groups.others : groups.rest;
    group.contacts += 1;
    add(group);
  });
  const clusters = cluster.reduce((most, c) => Math.max(most, c + 1), 0);
  return { ...groups, clusters };
}

function pixelsPerUnit(div) {
  const xa = div._fullLayout && div._fullLayout.xaxis;
  if (!xa || !xa.range) return 1;
  return xa._length / Math.abs(xa.range[1] - xa.range[0]);
}

/** Marker diameters in px of the grains, so that the disks keep the grains' size when zooming. */
function resizeGrains(div) {
  const data = div.data || [];
  const index = data.findIndex((trace) => trace.uid === 'grains');
  if (index < 0) return;
  const scale = pixelsPerUnit(div);
  const radii = div.__grainRadii || [];
  const size = radii.map((r) => Math.max(1, 2 * r * scale));
  if (div.__grainScale && Math.abs(div.__grainScale - scale) < 1e-6 * scale) return;
  div.__grainScale = scale;
  Plotly.restyle(div, { 'marker.size': [size] }, [index]);
}

function forceTraces(net, type) {
  const { classes, mobilised } = networkSegments(net);
  const data = [];
  let legend = true;
  classes.forEach((segments, c) => {
    if (segments.x.length === 0) return;
    const [lo, hi] = FORCE_CLASSES[c];
    const mid = Number.isFinite(hi) ? (lo + hi) / 2 : lo + 1;
    // One legend entry for all the classes (they toggle together).
    data.push({ uid: `chains-${c}`, type, mode: 'lines', x: segments.x, y: segments.y,
      name: 'force chains F/F_h > 1 (width ∝ F/F_h)', showlegend: legend,
      meta: Number.isFinite(hi) ? `${lo} ≤ F/F_h < ${hi}` : `F/F_h ≥ ${lo}`,
      legendgroup: 'chains', line: { color: '#7d7d7d', width: WIDTH_PER_FORCE * mid }, connectgaps: false,
      hoverinfo: 'skip' });
    legend = false;
  });
  data.push({ uid: 'mobilised', type, mode: 'lines', x: mobilised.x, y: mobilised.y,
    name: 'η ≥ 0.95 (C_0.05)', line: { color: '#000', width: 1.6 }, connectgaps: false, hoverinfo: 'skip' });
  return data;
}

export const CLUSTER_COLORS = { largest: '#c0262d', others: COLORS.main, rest: '#bcc3cb' };

function clusterTraces(net, type) {
  const { largest, others, rest, clusters } = clusterSegments(net);
  const lines = (uid, group, color, width, name) => ({ uid, type, mode: 'lines', x: group.x, y: group.y, name,
    line: { color, width }, connectgaps: false, hoverinfo: 'skip' });
  // The grey ones first, so that the clusters are drawn over them.
  return [
    lines('clusters-rest', rest, CLUSTER_COLORS.rest, 0.8, `not critical (${rest.contacts})`),
    lines('clusters-others', others, CLUSTER_COLORS.others, 1.6,
      `other critical clusters (${Math.max(0, clusters - 1)}; ${others.contacts} contacts)`),
    lines('clusters-largest', largest, CLUSTER_COLORS.largest, 2.4, `largest critical cluster (${largest.contacts} contacts)`),
  ];
}

/** Fig. 6 with the contacts coloured by force (`colour` 'force') or by critical cluster ('clusters'). */
export async function drawNetwork(div, main, colour) {
  const net = main.network;
  const { x, y, r, fixed } = net.grains;
  const n = x.length;
  const useGl = n > 3000 && webglAvailable();
  const type = useGl ? 'scattergl' : 'scatter';
  const data = [
    { uid: 'grains', type, mode: 'markers', x, y, name: `grains (${n}; base darker)`,
      customdata: r,
      marker: { size: r.map(() => 4), color: fixed.map((f) => (f ? '#b4bcc6' : '#e4e9ef')),
        line: { color: '#c9d1da', width: useGl ? 0 : 0.4 } },
      hovertemplate: 'x = %{x:.2f} D<br>y = %{y:.2f} D<br>r = %{customdata:.3f} D<extra></extra>' },
    ...(colour === 'clusters' ? clusterTraces(net, type) : forceTraces(net, type)),
  ];

  const xmin = Math.min(0, ...x.filter(finite));
  const xmax = Math.max(finite(net.width) ? net.width : 0, ...x.filter(finite));
  const ymax = Math.max(1, ...y.filter(finite).map((v, i) => v + (r[i] || 0)));
  const ymin = Math.min(0, ...y.filter(finite)) - 1;
  const widthPx = div.clientWidth || 900;
  const plotW = widthPx - 80;
  const height = Math.round(Math.min(720, Math.max(260, plotW * (ymax - ymin) / (xmax - xmin + 2) + 110)));
  const layout = baseLayout({
    margin: { l: 56, r: 18, t: 24, b: 48 },
    xaxis: axis('x / D (downhill →)', { range: [xmin - 1, xmax + 1], showgrid: false, constrain: 'domain' }),
    yaxis: axis('y / D', { range: [ymin, ymax + 1], scaleanchor: 'x', scaleratio: 1, showgrid: false, constrain: 'domain' }),
    height,
    dragmode: 'zoom',
    // Keeps the user's zoom when the colouring or the snapshot of the same run changes.
    uirevision: main.run.id,
  });
  const caption = document.getElementById('network-theta');
  if (caption) caption.textContent = finite(net.theta) ? `θ = ${net.theta.toFixed(2)}°` : '';
  div.__grainRadii = r;
  div.__grainScale = null;
  await draw(div, data, layout);
  resizeGrains(div);
  if (!div.__grainListener) {
    div.__grainListener = true;
    div.on('plotly_relayout', () => resizeGrains(div));
    div.on('plotly_afterplot', () => resizeGrains(div));
  }
}

export function purge(div) {
  if (div && div.data) Plotly.purge(div);
  if (div) div.__grainListener = false;
}
