// The study launch form: base parameters, axes as `field: v1, v2` lines, optional explicit
// points; the server's 422 messages next to what they name.

import { api, ApiError } from './api.js';
import { PARAMS } from './params.js';
import { openLink, studies, studyHref } from './study-common.js';
import { refreshStudies, renderStudies, schedulePoll } from './study-list.js';
import { $, el } from './util.js';

const BASE_PARAMS = () => PARAMS.filter((spec) => spec.name !== 'name');

export function buildBaseFields() {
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

export async function onStudySubmit(event) {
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

export function resetStudyForm() {
  $('#study-form').reset();
  clearStudyErrors();
}
