// The launch form: one field a run parameter (params.js), set to the paper's value; a launched
// run joins the runs table at once, and the server's 422 messages go next to their fields. A
// field that applies only with some values of others (the rain's, with preparation "rain") is
// shown only then, and sent otherwise as null: the default, which the server takes with any.

import { api, ApiError } from './api.js';
import { PARAMS, applies } from './params.js';
import { refreshRuns, renderRuns, schedulePoll } from './runs-table.js';
import { state } from './state.js';
import { showTokenField } from './token-field.js';
import { $, el } from './util.js';

/** Builds the fields from PARAMS: call after GET /params has updated it. */
export function initRunForm() {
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
  form.addEventListener('input', showApplicableFields);
  form.addEventListener('submit', onSubmit);
  $('#launch-reset').addEventListener('click', () => { resetForm(); clearErrors(); });
}

function resetForm() {
  for (const spec of PARAMS) {
    const input = document.getElementById(`param-${spec.name}`);
    input.value = spec.default === '' ? '' : String(spec.default);
  }
  showApplicableFields();
}

/** The raw values of the form's fields, by name. */
function formValues() {
  return Object.fromEntries(PARAMS.map((spec) => [spec.name, document.getElementById(`param-${spec.name}`).value]));
}

function showApplicableFields() {
  const values = formValues();
  for (const spec of PARAMS) {
    if (!spec.onlyWith) continue;
    document.querySelector(`#launch-form .field[data-field-wrap="${CSS.escape(spec.name)}"]`).hidden = !applies(spec, values);
  }
}

function clearErrors() {
  for (const node of document.querySelectorAll('#launch-form .field-error')) node.textContent = '';
  for (const node of document.querySelectorAll('#launch-form .field.invalid')) node.classList.remove('invalid');
  $('#form-error').textContent = '';
  $('#launch-status').textContent = '';
}

function formBody() {
  const values = formValues();
  const body = {};
  for (const spec of PARAMS) {
    const raw = values[spec.name];
    if (!applies(spec, values)) { body[spec.name] = null; continue; }
    if (spec.type === 'string' || spec.type === 'enum') {
      body[spec.name] = raw;
      continue;
    }
    const text = raw.trim();
    if (text === '') { body[spec.name] = null; continue; }  // null: the server's default
    const number = Number(text);
    body[spec.name] = Number.isFinite(number) ? number : text;  // the server names a bad value
  }
  // A height sets the grains, which the server refuses beside it.
  if (typeof body.height === 'number' && body.height > 0) body.grains = null;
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
      state.runs.add(run);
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
