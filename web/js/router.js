// The page's URL: /?run=<id>[&overlay=<id>] or /?study=<id> (history.pushState), and the view
// it shows; one view at a time.

import { renderOverlayOptions, renderView } from './run-view.js';
import { showStudy } from './studies.js';
import { state } from './state.js';
import { $ } from './util.js';

export function readUrl() {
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

/** Goes to `target` ({run, overlay} or {study}); `replace` swaps the history entry and does not scroll. */
export function navigate(target, { replace = false } = {}) {
  const url = urlFor(target);
  if (replace) window.history.replaceState(target, '', url);
  else window.history.pushState(target, '', url);
  applyRoute(target);
  if (target.run && !replace) $('#run-view').scrollIntoView({ behavior: 'smooth', block: 'start' });
  else if (target.study && !replace) $('#study-view').scrollIntoView({ behavior: 'smooth', block: 'start' });
}

export function applyRoute({ run, overlay, study }) {
  state.view.id = run || null;
  state.view.overlay = overlay || null;
  renderOverlayOptions();
  renderView();
  // One view at a time: a run's link in a study opens the run, and Back goes to the study.
  showStudy(run ? null : study || null);
}
