// Small helpers shared by the modules of the page: DOM building and formatting.

export const $ = (sel, root = document) => root.querySelector(sel);
export const el = (tag, props = {}, ...children) => {
  const node = document.createElement(tag);
  for (const [key, value] of Object.entries(props)) {
    if (value === undefined || value === null || value === false) continue;
    if (key === 'class') node.className = value;
    else if (key === 'text') node.textContent = value;
    else if (key.startsWith('data-') || key === 'role' || key.startsWith('aria-') || key === 'for') node.setAttribute(key, value);
    else node[key] = value;
  }
  node.append(...children.filter((c) => c !== null && c !== undefined));
  return node;
};
export const finite = (v) => typeof v === 'number' && Number.isFinite(v);

// ---------------------------------------------------------------------------------------------
// Formatting

export function parseTime(value) {
  if (value === null || value === undefined || value === '') return null;
  if (typeof value === 'number') return new Date(value > 1e12 ? value : value * 1000);
  const d = new Date(value);
  return Number.isNaN(d.getTime()) ? null : d;
}

export function formatTime(value) {
  const d = parseTime(value);
  if (!d) return '—';
  const pad = (n) => String(n).padStart(2, '0');
  return `${d.getFullYear()}-${pad(d.getMonth() + 1)}-${pad(d.getDate())} ${pad(d.getHours())}:${pad(d.getMinutes())}:${pad(d.getSeconds())}`;
}

export function formatDuration(seconds) {
  if (!finite(seconds) || seconds < 0) return '';
  if (seconds < 60) return `${Math.max(1, Math.round(seconds))} s`;
  if (seconds < 3600) return `${Math.round(seconds / 60)} min`;
  const h = Math.floor(seconds / 3600);
  return `${h} h ${Math.round((seconds - 3600 * h) / 60)} min`;
}

export function formatValue(value) {
  if (typeof value === 'number') return Number.isInteger(value) ? String(value) : String(+value.toPrecision(6));
  return String(value);
}

// Makes the rows of `tbody` those of `items`, in order: a row whose `signature(item)` has not
// changed is kept as it is (no flicker, no lost focus or selection while the table is polled),
// a changed one is rebuilt by `buildRow(item)`, the rest removed. `selector` finds the rows,
// `datasetKey` is the dataset field that holds a row's id.
export function syncRows(tbody, items, { selector, datasetKey, signature, buildRow }) {
  const existing = new Map([...tbody.querySelectorAll(selector)].map((tr) => [tr.dataset[datasetKey], tr]));
  let previous = null;
  for (const item of items) {
    let tr = existing.get(item.id);
    const wanted = signature(item);
    if (!tr || tr.dataset.signature !== wanted) {
      const fresh = buildRow(item);
      fresh.dataset.signature = wanted;
      if (tr) tr.replaceWith(fresh);
      tr = fresh;
    }
    existing.delete(item.id);
    const before = previous ? previous.nextSibling : tbody.firstChild;
    if (tr !== before) tbody.insertBefore(tr, before);
    previous = tr;
  }
  for (const tr of existing.values()) tr.remove();
}
