// The studies' list (GET /studies, polled while a study is active, older pages on demand), its
// actions, and the poll of the list and of the open study.

import { ACTIVE, api, FINISHED } from './api.js';
import { PAGE_SIZE } from './paged-list.js';
import { changedParams } from './params.js';
import { badge, openLink, progressBlock, specChips, studies, studyHref } from './study-common.js';
import { loadStudy } from './study-view.js';
import { $, el, formatTime, formatValue, syncRows } from './util.js';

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

export function renderStudies() {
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

export async function loadMoreStudies() {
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
export function schedulePoll() {
  clearTimeout(studies.pollTimer);
  const active = viewActive() || [...studies.list.items.values()].some((study) => ACTIVE.has(study.status));
  studies.pollTimer = setTimeout(async () => {
    const work = [refreshStudies()];
    if (viewActive() && $('#study-view').dataset.state !== 'loading') work.push(loadStudy());
    await Promise.all(work);
    schedulePoll();
  }, active ? 1000 : 4000);
}

export async function studyAction(action, id, button) {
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

export function onTableClick(event) {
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
