// A listing the server returns a page at a time, newest first (GET /runs, GET /studies): the
// items known so far, from the polled first page and the older pages loaded with "Show older …",
// kept in one order by creation time. The runs (state.js) and the studies (studies.js) are each one.

import { parseTime } from './util.js';

/** The creation time in ms; an item without one sorts as the oldest. */
function createdKey(item) {
  const d = parseTime(item.created_at);
  return d ? d.getTime() : 0;
}

/** Items asked for per request, for the first page and for each older one. */
export const PAGE_SIZE = 50;

export class PagedList {
  items = new Map();     // id -> resource
  order = [];            // ids, newest first
  nextPageToken = null;  // the page after those loaded; null when there is none

  /** The listing's first page, as polled, with the token of the page after it. */
  mergeFirstPage(page, nextPageToken) {
    this.#put(page);
    if (page.length === 0) {
      this.items.clear();
    } else {
      // Items that were on the first page but are gone from the listing were deleted.
      const fresh = new Set(page.map((item) => item.id));
      const oldest = Math.min(...page.map(createdKey));
      for (const [id, item] of this.items) {
        if (!fresh.has(id) && createdKey(item) >= oldest) this.items.delete(id);
      }
    }
    this.#sort();
    // With older pages loaded, the first page's token would load them again: keep the one past them.
    if (this.order.length <= page.length) this.nextPageToken = nextPageToken || null;
  }

  /** An older page, loaded on demand, with the token of the page after it. */
  mergeOlderPage(page, nextPageToken) {
    this.#put(page);
    this.#sort();
    this.nextPageToken = nextPageToken || null;
  }

  /** An item just created: listed at once, before the next poll brings it. */
  add(item) {
    this.#put([item]);
    this.#sort();
  }

  #put(page) {
    for (const item of page) this.items.set(item.id, item);
  }

  #sort() {
    this.order = [...this.items.values()]
      .sort((a, b) => createdKey(b) - createdKey(a))
      .map((item) => item.id);
  }
}
