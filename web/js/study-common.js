// What the studies' modules share (study-list.js, study-form.js, study-view.js): their state, the
// links and the status blocks of a study.

import { ACTIVE } from './api.js';
import { PagedList } from './paged-list.js';
import { el, finite, formatValue } from './util.js';

export const studies = {
  list: new PagedList(),   // the first page (polled) and the pages loaded with "Show older studies"
  pollTimer: null,
  view: { id: null, token: 0, study: null, summary: null, summaryKey: null, done: false },
  hooks: { navigate: () => {}, showTokenField: () => {}, studiesListed: () => {} },
};

export const openLink = (href, text, props = {}) => el('a', { href, text, ...props });
export const runHref = (id) => `/?run=${encodeURIComponent(id)}`;
export const studyHref = (id) => `/?study=${encodeURIComponent(id)}`;

export function counts(study) {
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

export function progressBlock(study, testid) {
  const fraction = finite(study.progress) ? Math.min(1, Math.max(0, study.progress)) : 0;
  const bar = el('progress', { class: 'run-progress', 'data-testid': `${testid}-progress`, max: 1, value: fraction });
  bar.max = 1;
  bar.value = fraction;
  return el('div', { class: 'progress-wrap' }, ACTIVE.has(study.status) ? bar : null,
    el('span', { class: 'progress-text', 'data-testid': `${testid}-counts`,
      text: `${countsText(study)}${ACTIVE.has(study.status) ? ` · ${(100 * fraction).toFixed(1)} %` : ''}` }));
}

export function badge(status, testid) {
  return el('span', { class: `badge status-${status}`, 'data-testid': testid, text: status });
}

/** The axes of a study's spec as chips: `friction: 0.2, 0.5`, and its explicit points. */
export function specChips(spec) {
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
