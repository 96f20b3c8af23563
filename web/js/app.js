// The page of granular-server: runs table with live progress, launch form, and a finished run's
// six figures (with an optional second run overlaid) and its critical contacts (clusters.js);
// the studies (studies.js) at /?study=<id>.
// Plain ES modules, no build step.

import { api, ApiError, ACTIVE, FINISHED, getToken, setToken } from './api.js';
import { PARAMS, changedParams, applyServerParams } from './params.js';
import { drawSeries, drawPxi, drawPolar, drawFabric, drawForce, drawNetwork, purge } from './figures.js';
import { renderKeyNumbers } from './keynumbers.js';
import { renderClusters, purgeClusters } from './clusters.js';
import { $, el, finite, parseTime, formatTime, formatDuration, formatValue } from './util.js';
import { initStudies, refreshStudies, showStudy } from './studies.js';

// ---------------------------------------------------------------------------------------------
// State

const state = {
  runs: new Map(),          // id -> run resource (first page + pages loaded with "more")
  order: [],                // ids, newest first
  nextPageToken: null,
  samples: new Map(),       // id -> [{t, fraction}] for the time-left estimate
  pollTimer: null,
  // clustersId: the run whose critical contacts are drawn (or on their way).
  view: { id: null, overlay: null, token: 0, drawnId: null, drawnOverlay: null, clustersId: null },
  cache: new Map(),         // id -> {run, texture, series, network, clusters}
};

// ---------------------------------------------------------------------------------------------
// Runs table

function timeLeft(run) {
  const p = run.progress || {};
  const f = p.fraction;
  if (!finite(f)) return null;
  const now = performance.now() / 1000;
  let list = state.samples.get(run.id);
  // The fraction's rate changes between phases (bed, relax, tilt): estimate within one phase.
  if (!list || (list.length && list[list.length - 1].phase !== p.phase)) {
    list = [];
    state.samples.set(run.id, list);
  }
  if (list.length === 0 || list[list.length - 1].fraction !== f) list.push({ t: now, fraction: f, phase: p.phase });
  while (list.length > 2 && now - list[0].t > 60) list.shift();
  if (list.length < 2) return null;
  const first = list[0];
  const last = list[list.length - 1];
  const rate = (last.fraction - first.fraction) / (last.t - first.t);
  if (!(rate > 0)) return null;
  return (1 - f) / rate + (last.t - now);
}

function statusCell(run) {
  const td = el('td', { class: 'status' });
  td.append(el('span', { class: `badge status-${run.status}`, 'data-testid': 'run-status', text: run.status }));
  if (run.status === 'running' || run.status === 'queued') {
    const p = run.progress || {};
    const fraction = finite(p.fraction) ? Math.min(1, Math.max(0, p.fraction)) : 0;
    const bar = el('progress', { class: 'run-progress', 'data-testid': 'run-progress', max: 1, value: fraction });
    bar.max = 1;
    bar.value = fraction;
    const left = run.status === 'running' ? timeLeft(run) : null;
    const parts = [];
    if (p.phase) parts.push(p.phase);
    if (finite(p.theta)) parts.push(`θ = ${p.theta.toFixed(2)}°`);
    parts.push(`${(100 * fraction).toFixed(1)} %`);
    if (left !== null) parts.push(`~${formatDuration(left)} left`);
    td.append(el('div', { class: 'progress-wrap' }, bar,
      el('span', { class: 'progress-text', 'data-testid': 'progress-text', text: parts.join(' · ') })));
  } else if (run.status === 'failed' && run.error) {
    const message = typeof run.error === 'string' ? run.error : (run.error.message || run.error.detail || JSON.stringify(run.error));
    td.append(el('div', { class: 'run-error', text: message }));
  }
  // A run that went on from its checkpoint after a restart says so (docs/reliability.md).
  const checkpoint = run.checkpoint || {};
  if (checkpoint.resumes > 0) {
    const times = checkpoint.resumes === 1 ? 'once' : `${checkpoint.resumes} times`;
    td.append(el('div', { class: 'run-note', 'data-testid': 'run-resumed',
      text: `resumed ${times}, last after tilt step ${checkpoint.resumed_from_step}` }));
  }
  if (checkpoint.refused) {
    td.append(el('div', { class: 'run-note', text: `checkpoint refused: ${checkpoint.refused}` }));
  }
  return td;
}

function paramsCell(run) {
  const changed = changedParams(run.params);
  const td = el('td', { class: 'params' });
  if (changed.length === 0) {
    td.append(el('span', { class: 'muted', text: 'paper defaults' }));
  } else {
    for (const [name, value] of changed) {
      td.append(el('code', { class: 'param', 'data-param': name, text: `${name}=${formatValue(value)}` }), ' ');
    }
  }
  return td;
}

function runRow(run) {
  const tr = el('tr', { 'data-run-id': run.id, 'data-status': run.status, 'data-testid': 'run-row' });
  if (state.view.id === run.id) tr.classList.add('selected');
  const name = run.name || run.id;
  tr.append(
    el('td', { class: 'name' }, el('a', { href: `/?run=${encodeURIComponent(run.id)}`, 'data-action': 'open', text: name }),
      el('div', { class: 'muted id', text: run.id })),
    statusCell(run),
    paramsCell(run),
    el('td', { class: 'num theta-c', 'data-testid': 'run-theta-c',
      text: run.result && finite(run.result.theta_c) ? `${run.result.theta_c.toFixed(2)}°` : '—' }),
    el('td', { class: 'created', text: formatTime(run.created_at) }),
  );
  const actions = el('td', { class: 'actions' });
  if (ACTIVE.has(run.status)) actions.append(el('button', { type: 'button', 'data-action': 'cancel', text: 'Cancel', class: 'small' }));
  if (FINISHED.has(run.status)) actions.append(el('button', { type: 'button', 'data-action': 'delete', text: 'Delete', class: 'small danger' }));
  tr.append(actions);
  return tr;
}

function rowSignature(run) {
  return JSON.stringify([run.status, run.progress, run.result && run.result.theta_c, run.name, state.view.id === run.id,
    run.checkpoint,
    run.status === 'running' ? Math.floor(performance.now() / 5000) : 0]);
}

function renderRuns() {
  const tbody = $('#runs-body');
  const wanted = state.order.map((id) => state.runs.get(id)).filter(Boolean);
  const existing = new Map([...tbody.querySelectorAll('tr[data-run-id]')].map((tr) => [tr.dataset.runId, tr]));
  let previous = null;
  for (const run of wanted) {
    let tr = existing.get(run.id);
    const signature = rowSignature(run);
    if (!tr || tr.dataset.signature !== signature) {
      const fresh = runRow(run);
      fresh.dataset.signature = signature;
      if (tr) tr.replaceWith(fresh);
      tr = fresh;
    }
    existing.delete(run.id);
    const before = previous ? previous.nextSibling : tbody.firstChild;
    if (tr !== before) tbody.insertBefore(tr, before);
    previous = tr;
  }
  for (const tr of existing.values()) tr.remove();
  $('#runs-empty').hidden = wanted.length > 0;
  $('#runs-more').hidden = !state.nextPageToken;
  renderOverlayOptions();
}

function createdKey(run) {
  const d = parseTime(run.created_at);
  return d ? d.getTime() : 0;
}

function mergeRuns(runs, { replaceFirstPage }) {
  const fresh = new Set();
  for (const run of runs) {
    state.runs.set(run.id, run);
    fresh.add(run.id);
  }
  if (replaceFirstPage) {
    // Runs that were on the first page but are gone from the listing were deleted.
    const cutoff = runs.length ? Math.min(...runs.map(createdKey)) : Infinity;
    for (const [id, run] of state.runs) {
      if (!fresh.has(id) && createdKey(run) >= cutoff) state.runs.delete(id);
    }
    if (runs.length === 0) state.runs.clear();
  }
  state.order = [...state.runs.values()]
    .sort((a, b) => createdKey(b) - createdKey(a))
    .map((run) => run.id);
}

async function refreshRuns() {
  try {
    const page = await api.listRuns({ limit: 50 });
    mergeRuns(page.runs || [], { replaceFirstPage: true });
    if (state.order.length <= (page.runs || []).length) state.nextPageToken = page.next_page_token || null;
    $('#runs-error').textContent = '';
    renderRuns();
    onRunsUpdated();
  } catch (error) {
    if (error.status === 401) showTokenField();
    $('#runs-error').textContent = error.status === 401
      ? 'This server shows its runs only with its API token: enter it in the launch form.'
      : `Cannot list the runs: ${error.message}`;
  }
}

async function loadMoreRuns() {
  if (!state.nextPageToken) return;
  try {
    const page = await api.listRuns({ limit: 50, pageToken: state.nextPageToken });
    mergeRuns(page.runs || [], { replaceFirstPage: false });
    state.nextPageToken = page.next_page_token || null;
    renderRuns();
  } catch (error) {
    $('#runs-error').textContent = `Cannot list more runs: ${error.message}`;
  }
}

function schedulePoll() {
  clearTimeout(state.pollTimer);
  const active = [...state.runs.values()].some((run) => ACTIVE.has(run.status));
  state.pollTimer = setTimeout(async () => {
    await refreshRuns();
    schedulePoll();
  }, active ? 1000 : 4000);
}

async function onTableClick(event) {
  const target = event.target.closest('[data-action]');
  if (!target) return;
  const tr = target.closest('tr[data-run-id]');
  if (!tr) return;
  const id = tr.dataset.runId;
  const action = target.dataset.action;
  if (action === 'open') {
    if (event.ctrlKey || event.metaKey || event.shiftKey || event.button === 1) return;
    event.preventDefault();
    navigate({ run: id, overlay: null });
    return;
  }
  target.disabled = true;
  try {
    if (action === 'cancel') {
      await api.cancelRun(id);
    } else if (action === 'delete') {
      const run = state.runs.get(id);
      if (!window.confirm(`Delete run "${(run && run.name) || id}" and its files?`)) { target.disabled = false; return; }
      await api.deleteRun(id);
      state.runs.delete(id);
      state.cache.delete(id);
      if (state.view.id === id) navigate({ run: null, overlay: null });
      if (state.view.overlay === id) navigate({ run: state.view.id, overlay: null }, { replace: true });
    }
  } catch (error) {
    if (error.status === 401) showTokenField();
    $('#runs-error').textContent = `${action} failed: ${error.message}`;
  }
  await refreshRuns();
}

/** A server started with --token wants it on POST and DELETE (and with --reads token on the
 * GETs of runs): ask for it after a 401. */
function showTokenField() {
  const wrap = $('#token-wrap');
  wrap.hidden = false;
  $('#api-token').value = getToken();
  $('#api-token').focus();
}

// ---------------------------------------------------------------------------------------------
// Launch form

function buildForm() {
  const form = $('#launch-form');
  const groups = new Map();
  for (const spec of PARAMS) {
    if (!groups.has(spec.group)) {
      const fieldset = el('fieldset', { class: 'param-group' }, el('legend', { text: spec.group }));
      groups.set(spec.group, fieldset);
      $('#launch-fields').append(fieldset);
    }
    const id = `param-${spec.name}`;
    let input;
    if (spec.type === 'enum') {
      input = el('select', { id, name: spec.name });
      for (const option of spec.options) input.append(el('option', { value: option, text: option }));
    } else {
      input = el('input', { id, name: spec.name, type: spec.type === 'string' ? 'text' : 'number',
        step: spec.type === 'integer' ? '1' : 'any', autocomplete: 'off' });
      if (spec.type === 'string') input.placeholder = 'optional';
    }
    input.setAttribute('data-param', spec.name);
    input.setAttribute('aria-describedby', `error-${spec.name}`);
    input.title = spec.help;
    const unit = spec.unit ? el('span', { class: 'unit', text: ` (${spec.unit})` }) : null;
    const field = el('div', { class: 'field', 'data-field-wrap': spec.name },
      el('label', { for: id, text: spec.label }, unit),
      input,
      el('small', { class: 'hint', text: spec.range ? `${spec.range}${spec.unit ? ` ${spec.unit}` : ''}` : '' }),
      el('span', { class: 'field-error', id: `error-${spec.name}`, 'data-field': spec.name, role: 'alert' }));
    groups.get(spec.group).append(field);
  }
  resetForm();
  form.addEventListener('submit', onSubmit);
  $('#api-token').addEventListener('change', (event) => {
    setToken(event.target.value.trim());
    refreshRuns();
    refreshStudies();
  });
  if (getToken()) $('#token-wrap').hidden = false;
  $('#launch-reset').addEventListener('click', () => { resetForm(); clearErrors(); });
}

function resetForm() {
  for (const spec of PARAMS) {
    const input = document.getElementById(`param-${spec.name}`);
    input.value = spec.default === '' ? '' : String(spec.default);
  }
}

function clearErrors() {
  for (const node of document.querySelectorAll('#launch-form .field-error')) node.textContent = '';
  for (const node of document.querySelectorAll('#launch-form .field.invalid')) node.classList.remove('invalid');
  $('#form-error').textContent = '';
  $('#launch-status').textContent = '';
}

function formBody() {
  const body = {};
  for (const spec of PARAMS) {
    const raw = document.getElementById(`param-${spec.name}`).value;
    if (spec.type === 'string' || spec.type === 'enum') {
      body[spec.name] = raw;
      continue;
    }
    const text = raw.trim();
    if (text === '') { body[spec.name] = null; continue; }  // null: the server's default
    const number = Number(text);
    body[spec.name] = Number.isFinite(number) ? number : text;  // the server names a bad value
  }
  return body;
}

async function onSubmit(event) {
  event.preventDefault();
  clearErrors();
  const button = $('#launch-submit');
  button.disabled = true;
  $('#launch-status').textContent = 'Submitting…';
  try {
    const run = await api.createRun(formBody());
    $('#launch-status').textContent = `Run ${run.name ? `"${run.name}" ` : ''}${run.id} is ${run.status}.`;
    if (run && run.id) {
      state.runs.set(run.id, run);
      mergeRuns([], { replaceFirstPage: false });
      renderRuns();
    }
    await refreshRuns();
    schedulePoll();
  } catch (error) {
    $('#launch-status').textContent = '';
    if (error.status === 401) showTokenField();
    showFormErrors(error);
  } finally {
    button.disabled = false;
  }
}

function showFormErrors(error) {
  const problem = error instanceof ApiError ? error.problem : null;
  const errors = problem && Array.isArray(problem.errors) ? problem.errors : [];
  const general = [];
  let first = null;
  for (const item of errors) {
    const target = item.field ? document.querySelector(`#launch-form .field-error[data-field="${CSS.escape(item.field)}"]`) : null;
    if (target) {
      target.textContent = target.textContent ? `${target.textContent}; ${item.message}` : item.message;
      target.closest('.field').classList.add('invalid');
      first = first || document.getElementById(`param-${item.field}`);
    } else {
      general.push(item.field ? `${item.field}: ${item.message}` : item.message);
    }
  }
  if (errors.length === 0 || general.length) {
    const status = error.status ? ` (HTTP ${error.status})` : '';
    $('#form-error').textContent = [errors.length ? '' : `${error.message}${status}`, ...general].filter(Boolean).join(' · ');
  }
  if (first) first.focus();
}

// ---------------------------------------------------------------------------------------------
// Run view

const FIGURES = ['fig-series', 'fig-pxi', 'fig-polar', 'fig-fabric', 'fig-force', 'fig-network'];

function seriesEvery(run) {
  const p = run.params || {};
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

function setViewState(value) {
  $('#run-view').dataset.state = value;
}

function showRunHeader(run) {
  $('#view-title').textContent = run.name || run.id;
  $('#view-id').textContent = run.id;
  const parts = [`status: ${run.status}`];
  if (run.created_at) parts.push(`created ${formatTime(run.created_at)}`);
  if (run.finished_at) parts.push(`finished ${formatTime(run.finished_at)}`);
  const changed = changedParams(run.params);
  parts.push(changed.length ? changed.map(([k, v]) => `${k}=${formatValue(v)}`).join(', ') : 'paper parameters');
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
// an unconverged solve in those steps.
function showSolverWarning(run) {
  const warning = $('#view-solver-warning');
  const result = run.result || {};
  const unconverged = result.unconverged_steps;
  warning.hidden = !(finite(unconverged) && unconverged > 0);
  if (warning.hidden) return;
  const share = finite(result.tilt_steps) && result.tilt_steps > 0 ? ` (${(100 * unconverged / result.tilt_steps).toFixed(1)} %)` : '';
  warning.textContent = `Solver: ${unconverged} of ${result.tilt_steps ?? '?'} tilt steps${share} reached the sweep cap ` +
    `(max_iterations) without converging; the series shows which (Fig. 1, iterations).`;
}

async function renderView() {
  const { id, overlay } = state.view;
  const section = $('#run-view');
  const token = ++state.view.token;
  document.querySelectorAll('#runs-body tr[data-run-id]').forEach((tr) => tr.classList.toggle('selected', tr.dataset.runId === id));
  if (!id) {
    section.hidden = true;
    setViewState('empty');
    FIGURES.forEach((fig) => purge(document.getElementById(fig)));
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

function renderOverlayOptions() {
  const select = $('#overlay-select');
  const current = state.view.overlay || '';
  const options = [el('option', { value: '', text: '— none —' })];
  for (const id of state.order) {
    const run = state.runs.get(id);
    if (!run || run.status !== 'succeeded' || id === state.view.id) continue;
    const changed = changedParams(run.params).map(([k, v]) => `${k}=${formatValue(v)}`).join(', ');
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
function onRunsUpdated() {
  const { id } = state.view;
  if (!id) return;
  const run = state.runs.get(id);
  const shown = $('#run-view').dataset.state;
  if (run && run.status === 'succeeded' && ACTIVE.has(shown)) {
    state.cache.delete(id);
    renderView();
  } else if (run && ACTIVE.has(shown)) {
    showRunHeader(run);
  }
}

// ---------------------------------------------------------------------------------------------
// Routing: /?run=<id>&overlay=<id>, or /?study=<id>

function readUrl() {
  const query = new URLSearchParams(window.location.search);
  return { run: query.get('run'), overlay: query.get('overlay'), study: query.get('study') };
}

function urlFor({ run, overlay, study }) {
  const query = new URLSearchParams();
  if (run) query.set('run', run);
  if (run && overlay) query.set('overlay', overlay);
  if (!run && study) query.set('study', study);
  const text = query.toString();
  return text ? `/?${text}` : '/';
}

function navigate(target, { replace = false } = {}) {
  const url = urlFor(target);
  if (replace) window.history.replaceState(target, '', url);
  else window.history.pushState(target, '', url);
  applyRoute(target);
  if (target.run && !replace) $('#run-view').scrollIntoView({ behavior: 'smooth', block: 'start' });
  else if (target.study && !replace) $('#study-view').scrollIntoView({ behavior: 'smooth', block: 'start' });
}

function applyRoute({ run, overlay, study }) {
  state.view.id = run || null;
  state.view.overlay = overlay || null;
  renderOverlayOptions();
  renderView();
  // One view at a time: a run's link in a study opens the run, and Back goes to the study.
  showStudy(run ? null : study || null);
}

// ---------------------------------------------------------------------------------------------

async function init() {
  try {
    applyServerParams(await api.params());  // the server's defaults and bounds
  } catch {
    // An older server without GET /params: the embedded copy of run_params.hpp stands.
  }
  buildForm();
  initStudies({ navigate, showTokenField });
  $('#network-snapshot').addEventListener('change', onSnapshotChange);
  $('#network-colour').addEventListener('change', onColourChange);
  $('#runs-body').addEventListener('click', onTableClick);
  $('#runs-more').addEventListener('click', loadMoreRuns);
  $('#overlay-select').addEventListener('change', (event) => {
    navigate({ run: state.view.id, overlay: event.target.value || null }, { replace: true });
  });
  $('#view-close').addEventListener('click', () => navigate({ run: null, overlay: null }));
  window.addEventListener('popstate', () => applyRoute(readUrl()));
  applyRoute(readUrl());
  refreshRuns().then(schedulePoll);
}

window.addEventListener('unhandledrejection', (event) => {
  // Every request above handles its own errors; show anything else on the page.
  const node = document.getElementById('page-error');
  if (node) node.textContent = `Unexpected error: ${event.reason && event.reason.message ? event.reason.message : event.reason}`;
});

init();
