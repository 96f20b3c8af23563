// Studies: the list (study-list.js), the launch form (study-form.js) and the view at
// /?study=<id> (study-view.js), wired to the page.

import { studies } from './study-common.js';
import { buildBaseFields, onStudySubmit, resetStudyForm } from './study-form.js';
import { loadMoreStudies, onTableClick, refreshStudies, schedulePoll, studyAction } from './study-list.js';
import { onViewClick } from './study-view.js';
import { $ } from './util.js';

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

export { refreshStudies } from './study-list.js';
export { showStudy } from './study-view.js';
