// The page of granular-server, its entry: wires the runs (runs-table.js, run-form.js,
// run-view.js), the studies (studies.js) and the routing (router.js), then starts the polling.
// Plain ES modules, no build step.

import { api } from './api.js';
import { applyServerParams } from './params.js';
import { applyRoute, navigate, readUrl } from './router.js';
import { initRunForm } from './run-form.js';
import { initRunView } from './run-view.js';
import { initRunsTable, refreshRuns, schedulePoll, setStudyChoices } from './runs-table.js';
import { initStudies, refreshStudies } from './studies.js';
import { initTokenField, showTokenField } from './token-field.js';

async function init() {
  try {
    applyServerParams(await api.params());  // the server's defaults and bounds
  } catch {
    // An older server without GET /params: the embedded copy of run_params.hpp stands.
  }
  initRunForm();
  initTokenField(() => {
    refreshRuns();
    refreshStudies();
  });
  initStudies({ navigate, showTokenField, studiesListed: setStudyChoices });
  initRunView(navigate);
  initRunsTable();
  window.addEventListener('popstate', () => applyRoute(readUrl()));
  applyRoute(readUrl());
  refreshRuns().then(schedulePoll);
}

window.addEventListener('unhandledrejection', (event) => {
  // Every request handles its own errors; show anything else on the page.
  const node = document.getElementById('page-error');
  if (node) node.textContent = `Unexpected error: ${event.reason && event.reason.message ? event.reason.message : event.reason}`;
});

init();
