// The run view: a run's header and downloads, its six figures (figures.js) with an optional
// second run overlaid, its key numbers, the network's snapshot and colour tools, the section
// "The bed before the tilt" (bed.js), the section "Avalanches to their arrest" of a run with cycles
// (avalanches.js) and the section "Critical contacts" (clusters.js). A run
// still active is drawn once the polling sees it finish.

import { api, ACTIVE } from './api.js';
import { changedParams } from './params.js';
import { drawSeries, drawPxi, drawPolar, drawFabric, drawForce, drawNetwork, purge } from './figures.js';
import { renderKeyNumbers } from './keynumbers.js';
import { renderClusters, purgeClusters } from './clusters.js';
import { renderBed, purgeBed } from './bed.js';
import { renderAvalanches, purgeAvalanches } from './avalanches.js';
import { state } from './state.js';
import { $, el, finite, formatTime, formatValue } from './util.js';

const FIGURES = ['fig-series', 'fig-pxi', 'fig-polar', 'fig-fabric', 'fig-force', 'fig-network'];

function seriesEvery(run) {
  const p = run.params || {};
  // A run with cycles tilts back and up again: its steps are counted, not inferred from θ.
  if (finite(run.result && run.result.tilt_steps) && (p.cycles || 0) > 0) {
    return Math.max(1, Math.ceil(run.result.tilt_steps / (p.series_every || 1) / 4000));
  }
  // The run goes on onset_run_past_time (sqrt(D/g)) past theta_c, tilt_rate / time_step degrees each.
  const degreesPerTime = (p.tilt_rate || 1e-3) / (p.time_step || 0.02);
  const runPast = (p.onset_persistence_time ?? 1) + (p.onset_run_past_time ?? 0.5);
  const thetaEnd = finite(run.result && run.result.theta_c)
    ? run.result.theta_c + runPast * degreesPerTime : (p.theta_max ?? 40);
  const steps = Math.max(0, thetaEnd - (p.theta_start ?? 0)) / (p.tilt_rate || 1e-3) / (p.series_every || 1);
  return Math.max(1, Math.ceil(steps / 4000));
}

async function loadRunData(id, { network }) {
  const cached = state.cache.get(id);
  if (cached && (!network || cached.network)) return cached;
  const run = await api.getRun(id);
  if (run.status !== 'succeeded') return { run };
  const every = seriesEvery(run);
  const [texture, series, net] = await Promise.all([
    cached ? cached.texture : api.texture(id),
    cached ? cached.series : api.series(id, every),
    // A run may keep no snapshot (409): the other figures are still drawn.
    network ? api.network(id).catch((error) => ({ error })) : Promise.resolve(null),
  ]);
  const entry = { run, texture, series, network: net || (cached && cached.network) || null, every };
  state.cache.set(id, entry);
  return entry;
}

/** "friction=0.3, grains=300": the parameters that differ from the paper's, or ''. */
function changesText(params) {
  return changedParams(params).map(([k, v]) => `${k}=${formatValue(v)}`).join(', ');
}

function setViewState(value) {
  $('#run-view').dataset.state = value;
}

function showRunHeader(run) {
  $('#view-title').textContent = run.name || run.id;
  $('#view-id').textContent = run.id;
  const parts = [`status: ${run.status}`];
  if (run.created_at) parts.push(`created ${formatTime(run.created_at)}`);
  if (run.finished_at) parts.push(`finished ${formatTime(run.finished_at)}`);
  parts.push(changesText(run.params) || 'paper parameters');
  $('#view-meta').textContent = parts.join(' · ');
  // Each download saved under a name of the run; the XDMF names the HDF5 file <id>.h5, so the
  // two saved side by side open in ParaView.
  for (const [link, url, file] of [
    ['#download-h5', api.dataUrl(run.id), `${run.id}.h5`],
    ['#download-texture', api.textureUrl(run.id), `${run.id}-texture.json`],
    ['#download-clusters', api.clustersUrl(run.id), `${run.id}-clusters.json`],
    ['#download-xdmf', api.xdmfUrl(run.id), `${run.id}.xmf`],
    ['#download-series-csv', api.seriesCsvUrl(run.id), `${run.id}-series.csv`],
    ['#download-texture-csv', api.textureCsvUrl(run.id), `${run.id}-texture.csv`],
  ]) {
    $(link).href = url;
    $(link).setAttribute('download', file);
  }
}

// A run whose solver hit its sweep cap is flagged: its forces (and so its texture) are those of
// an unconverged solve in those steps; so is one whose nncg solves fell back to Gauss–Seidel.
function showSolverWarning(run) {
  const warning = $('#view-solver-warning');
  const result = run.result || {};
  const unconverged = result.unconverged_steps;
  const fellBack = finite(result.fallback_steps) ? result.fallback_steps : 0;
  warning.hidden = !((finite(unconverged) && unconverged > 0) || fellBack > 0);
  if (warning.hidden) return;
  const share = finite(result.tilt_steps) && result.tilt_steps > 0 ? ` (${(100 * unconverged / result.tilt_steps).toFixed(1)} %)` : '';
  const parts = [];
  if (finite(unconverged) && unconverged > 0) {
    parts.push(`${unconverged} of ${result.tilt_steps ?? '?'} tilt steps${share} reached the sweep cap ` +
      '(max_iterations) without converging; the series shows which (Fig. 1, iterations).');
  }
  if (fellBack > 0) {
    parts.push(`On ${fellBack} step${fellBack > 1 ? 's' : ''} the nncg solver failed and Gauss–Seidel solved the step again.`);
  }
  warning.textContent = `Solver: ${parts.join(' ')}`;
}

export async function renderView() {
  const { id, overlay } = state.view;
  const section = $('#run-view');
  const token = ++state.view.token;
  document.querySelectorAll('#runs-body tr[data-run-id]').forEach((tr) => tr.classList.toggle('selected', tr.dataset.runId === id));
  if (!id) {
    section.hidden = true;
    setViewState('empty');
    FIGURES.forEach((fig) => purge(document.getElementById(fig)));
    purgeBed();
    purgeAvalanches();
    purgeClusters();
    $('#clusters-section').dataset.state = 'empty';
    state.view.clustersId = null;
    state.view.drawnId = null;
    state.view.drawnOverlay = null;
    document.title = 'granular-texture';
    return;
  }
  section.hidden = false;
  $('#view-error').textContent = '';
  setViewState('loading');
  section.dataset.runId = id;
  let main;
  try {
    main = await loadRunData(id, { network: true });
  } catch (error) {
    if (token !== state.view.token) return;
    $('#view-title').textContent = id;
    $('#view-meta').textContent = '';
    $('#view-error').textContent = error.status === 404 ? `No run "${id}".` : `Cannot load run ${id}: ${error.message}`;
    $('#figures').hidden = true;
    setViewState('error');
    return;
  }
  if (token !== state.view.token) return;
  showRunHeader(main.run);
  showSolverWarning(main.run);
  document.title = `${main.run.name || main.run.id} — granular-texture`;
  if (main.run.status !== 'succeeded') {
    $('#figures').hidden = true;
    $('#view-downloads').hidden = true;
    const reason = main.run.status === 'failed' && main.run.error
      ? ` ${typeof main.run.error === 'string' ? main.run.error : (main.run.error.message || JSON.stringify(main.run.error))}` : '';
    $('#view-error').textContent = ACTIVE.has(main.run.status)
      ? `The run is ${main.run.status}; its figures appear when it has finished.`
      : `The run ${main.run.status}; it has no figures.${reason}`;
    setViewState(main.run.status);
    return;
  }
  $('#figures').hidden = false;
  $('#view-downloads').hidden = false;
  let other = null;
  if (overlay && overlay !== id) {
    try {
      other = await loadRunData(overlay, { network: false });
      if (other.run.status !== 'succeeded') other = null;
    } catch {
      other = null;
    }
    if (!other) $('#view-error').textContent = `Run ${overlay} cannot be overlaid (not found or not finished).`;
  }
  if (token !== state.view.token) return;
  $('#overlay-select').value = other ? overlay : '';
  $('#fig-series').dataset.every = String(main.every);
  try {
    await Promise.all([
      drawSeries($('#fig-series'), main, other),
      drawPxi($('#fig-pxi'), main, other),
      drawPolar($('#fig-polar'), main),
      drawFabric($('#fig-fabric'), main, other),
      drawForce($('#fig-force'), main, other),
      renderBed(main.run),
      renderAvalanches(main.run, main.series, () => api.avalanches(id)),
    ]);
    if (state.view.drawnId !== id) await showNetwork(main);
  } catch (error) {
    if (token !== state.view.token) return;
    $('#view-error').textContent = `Cannot draw the figures: ${error.message}`;
    setViewState('error');
    return;
  }
  if (token !== state.view.token) return;
  renderKeyNumbers($('#key-numbers-body'), main.run, main.texture);
  $('#key-overlay-note').textContent = other ? `Overlay: ${other.run.name || other.run.id} (figures 1, 2, 4, 5).` : '';
  state.view.drawnId = id;
  state.view.drawnOverlay = other ? overlay : null;
  section.dataset.overlayId = other ? overlay : '';
  setViewState('ready');
  if (state.view.clustersId !== id) showClusters(main);
}

/**
 * The section "Critical contacts", drawn when the run's /clusters document arrives: the server
 * recomputes it over every snapshot, so the other figures do not wait for it. Its own state
 * (data-state, data-run-id) tells a test when it is drawn; a failure is shown in it.
 */
async function showClusters(main) {
  const id = main.run.id;
  const section = $('#clusters-section');
  state.view.clustersId = id;
  section.dataset.runId = id;
  section.dataset.state = 'loading';
  $('#clusters-error').textContent = '';
  try {
    main.clusters = main.clusters || await api.clusters(id);
    if (state.view.clustersId !== id) return;
    await renderClusters(main.clusters);
    if (state.view.clustersId !== id) return;
    section.dataset.state = 'ready';
  } catch (error) {
    if (state.view.clustersId !== id) return;
    purgeClusters();
    $('#clusters-figures').hidden = true;
    $('#clusters-summary').textContent = '';
    $('#clusters-error').textContent = `Cannot show the critical contacts: ${error.message}`;
    section.dataset.state = 'error';
  }
}

async function showNetwork(main) {
  const div = $('#fig-network');
  const select = $('#network-snapshot');
  const net = main.network;
  if (!net || net.error) {
    purge(div);
    div.replaceChildren(el('p', { class: 'muted', text: `No network snapshot: ${net && net.error ? net.error.message : 'none kept'}.` }));
    $('#network-tools').hidden = true;
    return;
  }
  // Removes the note of a run without snapshots, but never Plotly's own nodes: Plotly.react
  // redraws in them (another snapshot, another colouring).
  if (!div.data) div.replaceChildren();
  const thetas = Array.isArray(net.snapshot_thetas) ? net.snapshot_thetas : [];
  select.replaceChildren(...thetas.map((theta) => el('option', { value: String(theta), text: `θ = ${Number(theta).toFixed(2)}°` })));
  const current = thetas.findIndex((theta) => Math.abs(theta - net.theta) < 1e-9);
  if (current >= 0) select.selectedIndex = current;
  // An older server's network has no clusters: only the force colouring, as before.
  const clustered = Array.isArray(net.contacts.cluster);
  const colour = clustered ? $('#network-colour').value : 'force';
  $('#network-snapshot-tool').hidden = thetas.length < 2;
  $('#network-colour-tool').hidden = !clustered;
  $('#network-tools').hidden = thetas.length < 2 && !clustered;
  $('#network-key-force').hidden = colour !== 'force';
  $('#network-key-clusters').hidden = colour !== 'clusters';
  if (clustered) $('#network-critical-xi').textContent = formatValue(net.critical_xi);
  await drawNetwork(div, main, colour);
}

async function onColourChange() {
  const main = state.cache.get(state.view.id);
  if (!main || !main.network || main.network.error) return;
  setViewState('loading');
  try {
    await showNetwork(main);
  } catch (error) {
    $('#view-error').textContent = `Cannot draw the network: ${error.message}`;
  }
  setViewState('ready');
}

async function onSnapshotChange(event) {
  const id = state.view.id;
  const main = state.cache.get(id);
  if (!main) return;
  const theta = Number(event.target.value);
  setViewState('loading');
  try {
    main.network = await api.network(id, theta);
    if (state.view.id !== id) return;
    await showNetwork(main);
    setViewState('ready');
  } catch (error) {
    $('#view-error').textContent = `Cannot load the snapshot at θ = ${theta}: ${error.message}`;
    setViewState('ready');
  }
}

export function renderOverlayOptions() {
  const select = $('#overlay-select');
  const current = state.view.overlay || '';
  const options = [el('option', { value: '', text: '— none —' })];
  for (const id of state.runs.order) {
    const run = state.runs.items.get(id);
    if (!run || run.status !== 'succeeded' || id === state.view.id) continue;
    const changed = changesText(run.params);
    options.push(el('option', { value: id, text: `${run.name || id}${changed ? ` (${changed})` : ''}` }));
  }
  const signature = options.map((o) => `${o.value}:${o.textContent}`).join('|');
  if (select.dataset.signature !== signature) {
    select.replaceChildren(...options);
    select.dataset.signature = signature;
  }
  select.value = options.some((o) => o.value === current) ? current : '';
}

/** Re-renders a view that waited for its run to finish. */
export function onRunsUpdated() {
  const { id } = state.view;
  if (!id) return;
  const run = state.runs.items.get(id);
  const shown = $('#run-view').dataset.state;
  if (run && run.status === 'succeeded' && ACTIVE.has(shown)) {
    state.cache.delete(id);
    renderView();
  } else if (run && ACTIVE.has(shown)) {
    showRunHeader(run);
  }
}

/** `navigate(target, options)` is the router's: the overlay select and Close change the URL. */
export function initRunView(navigate) {
  $('#network-snapshot').addEventListener('change', onSnapshotChange);
  $('#network-colour').addEventListener('change', onColourChange);
  $('#overlay-select').addEventListener('change', (event) => {
    navigate({ run: state.view.id, overlay: event.target.value || null }, { replace: true });
  });
  $('#view-close').addEventListener('click', () => navigate({ run: null, overlay: null }));
}
