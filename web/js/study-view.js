// The study view at /?study=<id>: its runs, and the figures of its summary, polled until it has
// finished.

import { ACTIVE, api, FINISHED } from './api.js';
import { changedParams } from './params.js';
import { badge, counts, openLink, progressBlock, runHref, studies } from './study-common.js';
import { schedulePoll } from './study-list.js';
import {
  CLUSTER_QUANTITIES, drawStudyFigures, hasQuantity, pointLabel, purgeStudyFigures, quantityInfo, statText,
} from './studyfigures.js';
import { $, el, finite, formatTime, formatValue } from './util.js';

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
export async function loadStudy() {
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

export function onViewClick(event) {
  const link = event.target.closest('a[data-action="open-run"], a[data-action="open-study"]');
  if (!link || event.ctrlKey || event.metaKey || event.shiftKey || event.button === 1) return;
  event.preventDefault();
  if (link.dataset.action === 'open-run') studies.hooks.navigate({ run: link.dataset.runId });
  else studies.hooks.navigate({ study: link.dataset.studyId });
}
