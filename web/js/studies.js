// Studies: the list (polled), the launch form (base parameters, axes as `field: v1, v2` lines,
// optional explicit points; the server's 422 messages next to what they name) and the study view
// at /?study=<id> (its runs, and the figures of its summary, polled until it has finished).

import { api, ApiError, ACTIVE, FINISHED } from './api.js';
import { PARAMS, changedParams } from './params.js';
import { CLUSTER_QUANTITIES, drawStudyFigures, hasQuantity, purgeStudyFigures, pointLabel, quantityInfo, statText }
  from './studyfigures.js';
import { PAGE_SIZE, PagedList } from './paged-list.js';
import { $, el, finite, formatTime, formatValue, syncRows } from './util.js';

const studies = {
  list: new PagedList(),   // the first page (polled) and the pages loaded with "Show older studies"
  pollTimer: null,
  view: { id: null, token: 0, study: null, summary: null, summaryKey: null, done: false },
  hooks: { navigate: () => {}, showTokenField: () => {}, studiesListed: () => {} },
};

const openLink = (href, text, props = {}) => el('a', { href, text, ...props });
const runHref = (id) => `/?run=${encodeURIComponent(id)}`;
const studyHref = (id) => `/?study=${encodeURIComponent(id)}`;

function counts(study) {
  return study.counts || {};
}

/** "2/4 succeeded · 1 running · 1 queued". */
function countsText(study) {
  const c = counts(study);
  const total = study.runs_total ?? ((study.runs && study.runs.length) || 0);
  const parts = [`${c.succeeded ?? 0}/${total} succeeded`];
  for (const key of ['running', 'queued', 'failed', 'cancelled']) if (c[key]) parts.push(`${c[key]} ${key}`);
  return parts.join(' · ');
}

function progressBlock(study, testid) {
  const fraction = finite(study.progress) ? Math.min(1, Math.max(0, study.progress)) : 0;
  const bar = el('progress', { class: 'run-progress', 'data-testid': `${testid}-progress`, max: 1, value: fraction });
  bar.max = 1;
  bar.value = fraction;
  return el('div', { class: 'progress-wrap' }, ACTIVE.has(study.status) ? bar : null,
    el('span', { class: 'progress-text', 'data-testid': `${testid}-counts`,
      text: `${countsText(study)}${ACTIVE.has(study.status) ? ` · ${(100 * fraction).toFixed(1)} %` : ''}` }));
}

function badge(status, testid) {
  return el('span', { class: `badge status-${status}`, 'data-testid': testid, text: status });
}

/** The axes of a study's spec as chips: `friction: 0.2, 0.5`, and its explicit points. */
function specChips(spec) {
  const out = [];
  const vary = (spec && spec.vary) || {};
  for (const [field, values] of Object.entries(vary)) {
    out.push(el('code', { class: 'param', 'data-axis': field,
      text: `${field}: ${(Array.isArray(values) ? values : [values]).map(formatValue).join(', ')}` }), ' ');
  }
  const points = (spec && Array.isArray(spec.points)) ? spec.points : [];
  if (points.length) out.push(el('span', { class: 'muted', text: `${points.length} explicit point${points.length === 1 ? '' : 's'}` }));
  if (out.length === 0) out.push(el('span', { class: 'muted', text: '—' }));
  return out;
}

// ---------------------------------------------------------------------------------------------
// List

function studyRow(study) {
  const tr = el('tr', { 'data-study-id': study.id, 'data-status': study.status, 'data-testid': 'study-row' });
  if (studies.view.id === study.id) tr.classList.add('selected');
  const base = changedParams((study.spec && study.spec.base) || {});
  tr.append(
    el('td', { class: 'name' }, openLink(studyHref(study.id), study.name || study.id, { 'data-action': 'open' }),
      el('div', { class: 'muted id', text: study.id })),
    el('td', { class: 'status' }, badge(study.status, 'study-status'), progressBlock(study, 'study')),
    el('td', { class: 'params' }, ...specChips(study.spec)),
    el('td', { class: 'params' }, ...(base.length
      ? base.flatMap(([k, v]) => [el('code', { class: 'param', 'data-param': k, text: `${k}=${formatValue(v)}` }), ' '])
      : [el('span', { class: 'muted', text: 'paper defaults' })])),
    el('td', { class: 'created', text: formatTime(study.created_at) }),
  );
  const actions = el('td', { class: 'actions' });
  if (ACTIVE.has(study.status)) actions.append(el('button', { type: 'button', 'data-action': 'cancel', text: 'Cancel', class: 'small' }));
  if (FINISHED.has(study.status)) actions.append(el('button', { type: 'button', 'data-action': 'delete', text: 'Delete', class: 'small danger' }));
  tr.append(actions);
  return tr;
}

function rowSignature(study) {
  return JSON.stringify([study.status, study.counts, study.progress, study.name, studies.view.id === study.id]);
}

function renderStudies() {
  const tbody = $('#studies-body');
  const wanted = studies.list.order.map((id) => studies.list.items.get(id)).filter(Boolean);
  syncRows(tbody, wanted, {
    selector: 'tr[data-study-id]', datasetKey: 'studyId', signature: rowSignature, buildRow: studyRow,
  });
  $('#studies-empty').hidden = wanted.length > 0;
  $('#studies-more').hidden = !studies.list.nextPageToken;
  studies.hooks.studiesListed(wanted);
}

export async function refreshStudies() {
  try {
    const page = await api.listStudies({ limit: PAGE_SIZE });
    studies.list.mergeFirstPage(page.studies || [], page.next_page_token);
    $('#studies-error').textContent = '';
    renderStudies();
  } catch (error) {
    if (error.status === 401) studies.hooks.showTokenField();
    $('#studies-error').textContent = error.status === 401
      ? 'This server shows its studies only with its API token: enter it in the run launch form.'
      : `Cannot list the studies: ${error.message}`;
  }
}

async function loadMoreStudies() {
  if (!studies.list.nextPageToken) return;
  try {
    const page = await api.listStudies({ limit: PAGE_SIZE, pageToken: studies.list.nextPageToken });
    studies.list.mergeOlderPage(page.studies || [], page.next_page_token);
    renderStudies();
  } catch (error) {
    $('#studies-error').textContent = `Cannot list more studies: ${error.message}`;
  }
}

/** The open study is polled until it has finished (or is not found). */
function viewActive() {
  return Boolean(studies.view.id) && !studies.view.done;
}

/** One poll: the list, and the open study while it has not finished. */
function schedulePoll() {
  clearTimeout(studies.pollTimer);
  const active = viewActive() || [...studies.list.items.values()].some((study) => ACTIVE.has(study.status));
  studies.pollTimer = setTimeout(async () => {
    const work = [refreshStudies()];
    if (viewActive() && $('#study-view').dataset.state !== 'loading') work.push(loadStudy());
    await Promise.all(work);
    schedulePoll();
  }, active ? 1000 : 4000);
}

async function studyAction(action, id, button) {
  if (button) button.disabled = true;
  const errorNode = studies.view.id === id && !button?.closest('#studies-table') ? $('#study-error') : $('#studies-error');
  try {
    if (action === 'cancel') {
      await api.cancelStudy(id);
    } else if (action === 'delete') {
      const study = studies.list.items.get(id) || studies.view.study;
      if (!window.confirm(`Delete study "${(study && study.name) || id}"${study && study.runs_total ? ` and its ${study.runs_total} runs` : ''}?`)) {
        if (button) button.disabled = false;
        return;
      }
      await api.deleteStudy(id);
      studies.list.items.delete(id);
      if (studies.view.id === id) studies.hooks.navigate({ study: null });
    }
  } catch (error) {
    if (error.status === 401) studies.hooks.showTokenField();
    errorNode.textContent = `${action} failed: ${error.message}`;
    if (button) button.disabled = false;
  }
  await refreshStudies();
  if (studies.view.id === id) await loadStudy();
  schedulePoll();
}

function onTableClick(event) {
  const target = event.target.closest('[data-action]');
  if (!target) return;
  const tr = target.closest('tr[data-study-id]');
  if (!tr) return;
  const id = tr.dataset.studyId;
  if (target.dataset.action === 'open') {
    if (event.ctrlKey || event.metaKey || event.shiftKey || event.button === 1) return;
    event.preventDefault();
    studies.hooks.navigate({ study: id });
    return;
  }
  studyAction(target.dataset.action, id, target);
}

// ---------------------------------------------------------------------------------------------
// Launch form

const BASE_PARAMS = () => PARAMS.filter((spec) => spec.name !== 'name');

function buildBaseFields() {
  const wrap = $('#study-base-fields');
  const groups = new Map();
  for (const spec of BASE_PARAMS()) {
    if (!groups.has(spec.group)) {
      const fieldset = el('fieldset', { class: 'param-group' }, el('legend', { text: spec.group }));
      groups.set(spec.group, fieldset);
      wrap.append(fieldset);
    }
    const id = `study-param-${spec.name}`;
    const field = `base.${spec.name}`;
    let input;
    if (spec.type === 'enum') {
      input = el('select', { id, name: spec.name });
      input.append(el('option', { value: '', text: `default (${spec.default})` }));
      for (const option of spec.options) input.append(el('option', { value: option, text: option }));
    } else {
      input = el('input', { id, name: spec.name, type: spec.type === 'string' ? 'text' : 'number',
        step: spec.type === 'integer' ? '1' : 'any', autocomplete: 'off' });
      input.placeholder = spec.default === '' || spec.default === null || spec.default === undefined ? 'default' : String(spec.default);
    }
    input.setAttribute('data-param', spec.name);
    input.setAttribute('aria-describedby', `study-error-${spec.name}`);
    input.title = spec.help;
    const unit = spec.unit ? el('span', { class: 'unit', text: ` (${spec.unit})` }) : null;
    groups.get(spec.group).append(el('div', { class: 'field', 'data-field-wrap': field },
      el('label', { for: id, text: spec.label }, unit),
      input,
      el('span', { class: 'field-error', id: `study-error-${spec.name}`, 'data-study-field': field, role: 'alert' })));
  }
}

/** The base parameters typed in (empty fields are left to the server's default). */
function baseBody() {
  const base = {};
  for (const spec of BASE_PARAMS()) {
    const input = document.getElementById(`study-param-${spec.name}`);
    if (!input) continue;
    const text = input.value.trim();
    if (text === '') continue;
    if (spec.type === 'string' || spec.type === 'enum') { base[spec.name] = text; continue; }
    const number = Number(text);
    base[spec.name] = Number.isFinite(number) ? number : text;  // the server names a bad value
  }
  return base;
}

/** A value of an axis line: a number when it reads as one, else the text (quotes removed). */
function axisValue(text) {
  const unquoted = /^(['"]).*\1$/.test(text) ? text.slice(1, -1) : text;
  if (unquoted !== text) return unquoted;
  if (text === 'true') return true;
  if (text === 'false') return false;
  const number = Number(text);
  return text !== '' && Number.isFinite(number) ? number : text;
}

/**
 * `field: v1, v2, v3` a line (several lines, several axes) into {vary, errors}; empty lines and
 * lines starting with # are skipped.
 */
export function parseAxes(text) {
  const vary = {};
  const errors = [];
  String(text || '').split('\n').forEach((raw, i) => {
    const line = raw.trim();
    if (line === '' || line.startsWith('#')) return;
    const colon = line.indexOf(':');
    const field = colon > 0 ? line.slice(0, colon).trim() : '';
    const values = colon > 0 ? line.slice(colon + 1).split(',').map((v) => v.trim()) : [];
    if (!field || /\s/.test(field)) {
      errors.push(`line ${i + 1}: write "field: value, value, …" (e.g. friction: 0.2, 0.5)`);
    } else if (values.length === 0 || values.some((v) => v === '')) {
      errors.push(`line ${i + 1}: ${field} needs values separated by commas`);
    } else if (Object.prototype.hasOwnProperty.call(vary, field)) {
      errors.push(`line ${i + 1}: ${field} is already an axis`);
    } else {
      vary[field] = values.map(axisValue);
    }
  });
  return { vary, errors };
}

function parsePoints(text) {
  const trimmed = String(text || '').trim();
  if (trimmed === '') return { points: null, error: null };
  try {
    const points = JSON.parse(trimmed);
    if (!Array.isArray(points)) return { points: null, error: 'a JSON list of objects, e.g. [{"friction": 0.3, "grains": 300}]' };
    return { points, error: null };
  } catch (error) {
    return { points: null, error: `not JSON: ${error.message}` };
  }
}

function clearStudyErrors() {
  for (const node of document.querySelectorAll('#study-form .field-error')) node.textContent = '';
  for (const node of document.querySelectorAll('#study-form .field.invalid')) node.classList.remove('invalid');
  $('#study-form-error').textContent = '';
  $('#study-status').replaceChildren();
}

function addError(slot, message) {
  slot.textContent = slot.textContent ? `${slot.textContent}\n${message}` : message;
  const field = slot.closest('.field');
  if (field) field.classList.add('invalid');
}

/** The slot of a field the server names: name, base.<param>, vary..., points... */
function errorSlot(field) {
  const form = $('#study-form');
  const find = (name) => form.querySelector(`.field-error[data-study-field="${CSS.escape(name)}"]`);
  if (!field) return { slot: null };
  if (field === 'name') return { slot: find('name') };
  if (field === 'vary' || field.startsWith('vary.') || field.startsWith('vary[')) {
    return { slot: find('vary'), prefix: field === 'vary' ? '' : field.slice(5).replace(/^\./, '') };
  }
  if (field === 'points' || field.startsWith('points[') || field.startsWith('points.')) {
    return { slot: find('points'), prefix: field === 'points' ? '' : field };
  }
  if (field === 'base') return { slot: find('base') };
  if (field.startsWith('base.')) {
    const param = field.slice(5).split(/[.[]/)[0];
    const slot = find(`base.${param}`);
    if (slot) return { slot, base: true, prefix: field === `base.${param}` ? '' : field.slice(5) };
    return { slot: find('base'), base: true, prefix: field.slice(5) };
  }
  return { slot: null };
}

function showStudyErrors(error) {
  const problem = error instanceof ApiError ? error.problem : null;
  const errors = problem && Array.isArray(problem.errors) ? problem.errors : [];
  const general = [];
  let first = null;
  for (const item of errors) {
    const { slot, prefix, base } = errorSlot(item.field);
    if (slot) {
      addError(slot, prefix ? `${prefix}: ${item.message}` : item.message);
      if (base) $('#study-base').open = true;
      const input = slot.closest('.field') && slot.closest('.field').querySelector('input, select, textarea');
      first = first || input;
    } else {
      general.push(item.field ? `${item.field}: ${item.message}` : item.message);
    }
  }
  if (errors.length === 0 || general.length) {
    const status = error.status ? ` (HTTP ${error.status})` : '';
    const lead = error.status === 401
      ? 'This server wants its API token: enter it in the run launch form, then launch again.'
      : error.status === 429 ? `The queue is full, try again later: ${error.message}` : `${error.message}${status}`;
    $('#study-form-error').textContent = [errors.length ? '' : lead, ...general].filter(Boolean).join(' · ');
  }
  if (first) first.focus();
}

async function onStudySubmit(event) {
  event.preventDefault();
  clearStudyErrors();
  const { vary, errors } = parseAxes($('#study-axes').value);
  const { points, error: pointsError } = parsePoints($('#study-points').value);
  if (errors.length || pointsError) {
    for (const message of errors) addError($('#study-form .field-error[data-study-field="vary"]'), message);
    if (pointsError) addError($('#study-form .field-error[data-study-field="points"]'), pointsError);
    return;
  }
  const body = { name: $('#study-name').value, base: baseBody() };
  if (Object.keys(vary).length) body.vary = vary;
  if (points) body.points = points;
  const button = $('#study-submit');
  button.disabled = true;
  $('#study-status').textContent = 'Submitting…';
  try {
    const study = await api.createStudy(body);
    const status = $('#study-status');
    status.replaceChildren(`Study ${study.name ? `"${study.name}" ` : ''}`,
      openLink(studyHref(study.id), study.id, { 'data-action': 'open-study', 'data-study-id': study.id }),
      ` is ${study.status}${study.runs_total ? ` (${study.runs_total} runs)` : ''}.`);
    if (study && study.id) {
      studies.list.add(study);
      renderStudies();
    }
    await refreshStudies();
    schedulePoll();
  } catch (error) {
    $('#study-status').replaceChildren();
    if (error.status === 401) studies.hooks.showTokenField();
    showStudyErrors(error);
  } finally {
    button.disabled = false;
  }
}

function resetStudyForm() {
  $('#study-form').reset();
  clearStudyErrors();
}

// ---------------------------------------------------------------------------------------------
// Study view

function setViewState(value) {
  $('#study-view').dataset.state = value;
}

function samePoint(runPoint, point, axes) {
  return axes.every((k) => (runPoint || {})[k] === (point || {})[k]);
}

function showStudyHeader(study) {
  $('#study-title').textContent = study.name || study.id;
  $('#study-id').textContent = study.id;
  const axes = Array.isArray(study.axes) ? study.axes : Object.keys((study.spec && study.spec.vary) || {});
  const base = changedParams((study.spec && study.spec.base) || {});
  const parts = [`status: ${study.status}`];
  if (study.created_at) parts.push(`created ${formatTime(study.created_at)}`);
  parts.push(axes.length ? `varies ${axes.join(' × ')}` : 'no varied field');
  parts.push(base.length ? `base: ${base.map(([k, v]) => `${k}=${formatValue(v)}`).join(', ')}` : 'base: paper parameters');
  $('#study-meta').textContent = parts.join(' · ');
  $('#study-status-badge').replaceChildren(badge(study.status, 'study-view-status'));
  $('#study-progress').replaceChildren(progressBlock(study, 'study-view'));
  $('#study-cancel').hidden = !ACTIVE.has(study.status);
  $('#study-delete').hidden = !FINISHED.has(study.status);
  $('#study-summary-link').href = api.studySummaryUrl(study.id);
  $('#study-table-link').href = api.studyTableUrl(study.id);
  $('#study-table-link').setAttribute('download', `${study.id}-runs.csv`);
  $('#study-cancel').disabled = false;
  $('#study-delete').disabled = false;
  $('#study-view').dataset.studyId = study.id;
  document.title = `${study.name || study.id} — granular-texture`;
}

function runLink(run, text) {
  return openLink(runHref(run.id), text, { 'data-action': 'open-run', 'data-run-id': run.id,
    'data-testid': 'study-run-link', class: `run-link run-${run.status || 'unknown'}`, title: `${run.id}: ${run.status || ''}` });
}

function runProgress(run) {
  if (!ACTIVE.has(run.status)) return null;
  const fraction = finite(run.progress) ? Math.min(1, Math.max(0, run.progress))
    : finite(run.progress && run.progress.fraction) ? run.progress.fraction : 0;
  const bar = el('progress', { class: 'run-progress', max: 1, value: fraction });
  bar.max = 1;
  bar.value = fraction;
  return el('div', { class: 'progress-wrap' }, bar, el('span', { class: 'progress-text', text: `${(100 * fraction).toFixed(1)} %` }));
}

function renderStudyRuns(study) {
  const runs = Array.isArray(study.runs) ? study.runs : [];
  const rows = runs.map((run) => el('tr', { 'data-run-id': run.id, 'data-status': run.status, 'data-testid': 'study-run-row' },
    el('td', { class: 'name' }, runLink(run, run.id)),
    el('td', { class: 'params' }, ...Object.entries(run.point || {})
      .flatMap(([k, v]) => [el('code', { class: 'param', 'data-param': k, text: `${k}=${formatValue(v)}` }), ' '])),
    el('td', { class: 'status' }, badge(run.status, 'study-run-status'), runProgress(run)),
    el('td', { class: 'num', text: finite(run.theta_c) ? `${run.theta_c.toFixed(2)}°` : '—' })));
  $('#study-runs-body').replaceChildren(...rows);
}

function renderPoints(summary, study) {
  const listed = Array.isArray(summary.quantities) ? summary.quantities : ['theta_c', 'p_xi_0'];
  // The critical-contact quantities when the points have them, listed or not.
  const quantities = [...listed, ...CLUSTER_QUANTITIES.filter((q) => !listed.includes(q) && hasQuantity(summary, q))];
  const axes = Array.isArray(summary.axes) ? summary.axes : [];
  const head = el('tr', {}, el('th', { text: 'Point' }), el('th', { text: 'Runs' }),
    ...quantities.map((q) => {
      const info = quantityInfo(q);
      return el('th', { text: `${info.label}${info.unit ? ` (${info.unit})` : ''}`, title: `${q}: mean ± sd over the succeeded seeds` });
    }));
  $('#study-points-head').replaceChildren(head);
  const allRuns = Array.isArray(study && study.runs) ? study.runs : [];
  const rows = (summary.points || []).map((point, i) => {
    // Every run of the point (any status), else the succeeded ones the summary names.
    let runs = allRuns.filter((run) => samePoint(run.point, point.point, axes));
    if (runs.length === 0 && Array.isArray(point.run_ids)) runs = point.run_ids.map((id) => ({ id, status: 'succeeded' }));
    const links = el('div', { class: 'run-links' }, ...runs.flatMap((run, k) => [
      runLink(run, run.point && run.point.seed !== undefined ? `seed ${formatValue(run.point.seed)}` : `run ${k + 1}`), ' ']));
    return el('tr', { 'data-point-index': String(i), 'data-testid': 'study-point-row' },
      el('th', { scope: 'row', class: 'point' }, pointLabel(point.point, axes), links),
      el('td', { class: 'num', text: `${point.succeeded ?? 0}/${point.runs ?? runs.length}` }),
      ...quantities.map((q) => {
        const stats = point.stats && point.stats[q];
        return el('td', { class: 'num', 'data-quantity': q, 'data-mean': stats && finite(stats.mean) ? String(stats.mean) : '',
          title: statText(stats, q, { long: true }), text: statText(stats, q) });
      }));
  });
  $('#study-points-body').replaceChildren(...rows);
}

/** Loads (or reloads, while it runs) the open study; the summary again when its runs moved on. */
async function loadStudy() {
  const { id } = studies.view;
  if (!id) return;
  const token = studies.view.token;
  let study;
  try {
    study = await api.getStudy(id);
  } catch (error) {
    if (token !== studies.view.token) return;
    if (error.status === 401) studies.hooks.showTokenField();
    if (error.status === 404) studies.view.done = true;
    if (!studies.view.study) {
      $('#study-title').textContent = id;
      $('#study-meta').textContent = '';
      $('#study-body').hidden = true;
      setViewState('error');
    }
    $('#study-error').textContent = error.status === 404 ? `No study "${id}".` : `Cannot load study ${id}: ${error.message}`;
    return;
  }
  if (token !== studies.view.token) return;
  studies.view.study = study;
  $('#study-error').textContent = '';
  $('#study-body').hidden = false;
  showStudyHeader(study);
  renderStudyRuns(study);
  const c = counts(study);
  const key = JSON.stringify([study.status, c.succeeded, c.failed, c.cancelled]);
  if (key !== studies.view.summaryKey) {
    let summary;
    try {
      summary = await api.studySummary(id);
    } catch (error) {
      if (token !== studies.view.token) return;
      $('#study-error').textContent = `Cannot load the summary of study ${id}: ${error.message}`;
      setViewState('error');
      return;
    }
    if (token !== studies.view.token) return;
    try {
      await drawStudyFigures(summary);
    } catch (error) {
      if (token !== studies.view.token) return;
      $('#study-error').textContent = `Cannot draw the figures: ${error.message}`;
      setViewState('error');
      return;
    }
    if (token !== studies.view.token) return;
    studies.view.summary = summary;
    studies.view.summaryKey = key;
  }
  if (studies.view.summary) renderPoints(studies.view.summary, study);
  studies.view.done = FINISHED.has(study.status);
  // The status last, with the state: a test waits for both, and the figures are drawn by then.
  $('#study-view').dataset.status = study.status;
  setViewState('ready');
}

/** Shows the study of the URL (or none); called by the page's routing. */
export function showStudy(id) {
  const section = $('#study-view');
  const same = studies.view.id === (id || null);
  studies.view.id = id || null;
  document.querySelectorAll('#studies-body tr[data-study-id]')
    .forEach((tr) => tr.classList.toggle('selected', tr.dataset.studyId === studies.view.id));
  if (same && id) return;
  studies.view.token += 1;
  studies.view.study = null;
  studies.view.summary = null;
  studies.view.summaryKey = null;
  studies.view.done = false;
  if (!id) {
    section.hidden = true;
    setViewState('empty');
    purgeStudyFigures();
    delete section.dataset.studyId;
    delete section.dataset.status;
    return;
  }
  section.hidden = false;
  delete section.dataset.status;
  $('#study-error').textContent = '';
  $('#study-title').textContent = id;
  $('#study-id').textContent = id;
  $('#study-meta').textContent = '';
  $('#study-progress').replaceChildren();
  $('#study-status-badge').replaceChildren();
  $('#study-runs-body').replaceChildren();
  $('#study-points-body').replaceChildren();
  purgeStudyFigures();
  setViewState('loading');
  loadStudy().then(schedulePoll);
}

function onViewClick(event) {
  const link = event.target.closest('a[data-action="open-run"], a[data-action="open-study"]');
  if (!link || event.ctrlKey || event.metaKey || event.shiftKey || event.button === 1) return;
  event.preventDefault();
  if (link.dataset.action === 'open-run') studies.hooks.navigate({ run: link.dataset.runId });
  else studies.hooks.navigate({ study: link.dataset.studyId });
}

// ---------------------------------------------------------------------------------------------

/** `navigate({run} | {study})` (router.js), `showTokenField()` (token-field.js) and `studiesListed(studies)` (the runs table's filter), handed in by app.js. Call after GET /params. */
export function initStudies(hooks) {
  Object.assign(studies.hooks, hooks);
  buildBaseFields();
  $('#study-form').addEventListener('submit', onStudySubmit);
  $('#study-reset').addEventListener('click', resetStudyForm);
  $('#studies-body').addEventListener('click', onTableClick);
  $('#studies-more').addEventListener('click', loadMoreStudies);
  $('#study-view').addEventListener('click', onViewClick);
  $('#study-status').addEventListener('click', onViewClick);
  $('#study-close').addEventListener('click', () => studies.hooks.navigate({ study: null }));
  $('#study-cancel').addEventListener('click', (event) => studyAction('cancel', studies.view.id, event.currentTarget));
  $('#study-delete').addEventListener('click', (event) => studyAction('delete', studies.view.id, event.currentTarget));
  refreshStudies().then(schedulePoll);
}
