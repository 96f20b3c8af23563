// The state shared by the modules of the page: the runs listed (newest first) and the run
// view's selection, with the cache of the runs it has loaded.

import { PagedList } from './paged-list.js';

export const state = {
  runs: new PagedList(),    // the first page (polled) and the pages loaded with "Show older runs"
  runsStudy: '',            // the study whose runs the table shows (GET /runs?study=); '' every run
  // clustersId: the run whose critical contacts are drawn (or on their way).
  view: { id: null, overlay: null, token: 0, drawnId: null, drawnOverlay: null, clustersId: null },
  cache: new Map(),         // id -> {run, texture, series, network, clusters}
};
