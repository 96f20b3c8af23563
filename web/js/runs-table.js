// The runs table: its rows (status with live progress and time left, parameters, θc, actions),
// polled every second while a run is active (4 s otherwise), and older pages on demand.

import { api, ACTIVE, FINISHED } from './api.js';
import { PAGE_SIZE, PagedList } from './paged-list.js';
import { changedParams } from './params.js';
import { navigate } from './router.js';
import { onRunsUpdated, renderOverlayOptions } from './run-view.js';
import { state } from './state.js';
import { showTokenField } from './token-field.js';
import { $, el, finite, formatTime, formatDuration, formatValue, syncRows } from './util.js';

const table = {
  samples: new Map(),       // id -> [{t, fraction, phase}] for the time-left estimate
  pollTimer: null,
};

function timeLeft(run) {
  const p = run.progress || {};
  const f = p.fraction;
  if (!finite(f)) return null;
  const now = performance.now() / 1000;
  let list = table.samples.get(run.id);
  // The fraction's rate changes between phases (bed, relax, tilt): estimate within one phase.
  if (!list || (list.length && list[list.length - 1].phase !== p.phase)) {
    list = [];
    table.samples.set(run.id, list);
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

export function renderRuns() {
  const tbody = $('#runs-body');
  const wanted = state.runs.order.map((id) => state.runs.items.get(id)).filter(Boolean);
  syncRows(tbody, wanted, { selector: 'tr[data-run-id]', datasetKey: 'runId', signature: rowSignature, buildRow: runRow });
  $('#runs-empty').hidden = wanted.length > 0;
  $('#runs-more').hidden = !state.runs.nextPageToken;
  renderOverlayOptions();
}

export async function refreshRuns() {
  try {
    const study = state.runsStudy;
    const page = await api.listRuns({ limit: PAGE_SIZE, study: study || null });
    if (study !== state.runsStudy) return;  // the filter changed meanwhile: that answer is stale
    state.runs.mergeFirstPage(page.runs || [], page.next_page_token);
    $('#runs-error').textContent = '';
    renderRuns();
    onRunsUpdated();
  } catch (error) {
    if (error.status === 401) showTokenField();
    if (error.status === 404 && state.runsStudy) {
      // The study was deleted: back to every run.
      showStudyRuns('');
      return;
    }
    $('#runs-error').textContent = error.status === 401
      ? 'This server shows its runs only with its API token: enter it in the launch form.'
      : `Cannot list the runs: ${error.message}`;
  }
}

/** Shows the runs of `studyId` only ('' for every run), from a fresh first page. */
export function showStudyRuns(studyId) {
  state.runsStudy = studyId;
  state.runs = new PagedList();
  $('#runs-study').value = studyId;
  renderRuns();
  refreshRuns();
}

/** The filter's choices: every run, or the runs of one of `studies` (newest first). */
export function setStudyChoices(studies) {
  const select = $('#runs-study');
  const wanted = [['', 'every run'], ...studies.map((s) => [s.id, `the runs of study ${s.name || s.id}`])];
  const signature = JSON.stringify(wanted);
  if (select.dataset.signature === signature) return;
  select.dataset.signature = signature;
  select.replaceChildren(...wanted.map(([value, text]) => el('option', { value, text })));
  select.value = state.runsStudy;
}

async function loadMoreRuns() {
  if (!state.runs.nextPageToken) return;
  try {
    const page = await api.listRuns({
      limit: PAGE_SIZE, pageToken: state.runs.nextPageToken, study: state.runsStudy || null,
    });
    state.runs.mergeOlderPage(page.runs || [], page.next_page_token);
    renderRuns();
  } catch (error) {
    $('#runs-error').textContent = `Cannot list more runs: ${error.message}`;
  }
}

export function schedulePoll() {
  clearTimeout(table.pollTimer);
  const active = [...state.runs.items.values()].some((run) => ACTIVE.has(run.status));
  table.pollTimer = setTimeout(async () => {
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
      const run = state.runs.items.get(id);
      if (!window.confirm(`Delete run "${(run && run.name) || id}" and its files?`)) { target.disabled = false; return; }
      await api.deleteRun(id);
      state.runs.items.delete(id);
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

export function initRunsTable() {
  $('#runs-body').addEventListener('click', onTableClick);
  $('#runs-more').addEventListener('click', loadMoreRuns);
  $('#runs-study').addEventListener('change', (event) => showStudyRuns(event.target.value));
}
