// A thin client of the REST API of SPEC section 4 (same origin as the page): runs and studies.

/** An HTTP answer that is not 2xx; `problem` is the RFC 9457 body when there is one. */
export class ApiError extends Error {
  constructor(status, problem, fallback) {
    const detail = problem && (problem.detail || problem.title);
    super(detail || fallback || `HTTP ${status}`);
    this.status = status;
    this.problem = problem || null;
  }
}

const TOKEN_KEY = 'granular-token';

/** The bearer token of a server started with --token (asked for after a 401), if any. */
export function getToken() {
  try { return window.sessionStorage.getItem(TOKEN_KEY) || ''; } catch { return ''; }
}
export function setToken(token) {
  try {
    if (token) window.sessionStorage.setItem(TOKEN_KEY, token);
    else window.sessionStorage.removeItem(TOKEN_KEY);
  } catch { /* storage disabled: the token lives for this request only */ }
}

/** A fresh Idempotency-Key: a retry of the same POST with it cannot create a second run. */
function newKey() {
  if (window.crypto && typeof window.crypto.randomUUID === 'function') return window.crypto.randomUUID();
  const bytes = new Uint8Array(16);
  window.crypto.getRandomValues(bytes);
  return Array.from(bytes, (b) => b.toString(16).padStart(2, '0')).join('');
}

/** A POST that creates something: sent with a key, and sent again with it (twice at most) when
 *  the answer was lost on the way, so that the server makes the thing once. */
async function create(path, body) {
  const key = newKey();
  for (let attempt = 0; ; attempt++) {
    try {
      return await request('POST', path, body, { 'Idempotency-Key': key });
    } catch (error) {
      if (error instanceof ApiError || attempt >= 2) throw error;
      await new Promise((resolve) => setTimeout(resolve, 500));
    }
  }
}

async function request(method, path, body, headers = {}) {
  const init = { method, headers: { Accept: 'application/json', ...headers } };
  // Sent on reads too: a server started with --reads token wants it there as well.
  const token = getToken();
  if (token) init.headers.Authorization = `Bearer ${token}`;
  if (body !== undefined) {
    init.headers['Content-Type'] = 'application/json';
    init.body = JSON.stringify(body);
  }
  const response = await fetch(path, init);
  const type = response.headers.get('Content-Type') || '';
  let data = null;
  if (response.status !== 204 && /json/.test(type)) {
    try { data = await response.json(); } catch { data = null; }
  }
  if (!response.ok) throw new ApiError(response.status, data, `${method} ${path}: ${response.status}`);
  return data;
}

const enc = encodeURIComponent;

export const api = {
  listRuns({ limit = 50, pageToken = null, status = null, study = null } = {}) {
    const query = new URLSearchParams({ limit: String(limit) });
    if (pageToken) query.set('page_token', pageToken);
    if (status) query.set('status', status);
    if (study) query.set('study', study);
    return request('GET', `/runs?${query}`);
  },
  params: () => request('GET', '/params'),
  getRun: (id) => request('GET', `/runs/${enc(id)}`),
  createRun: (params) => create('/runs', params),
  cancelRun: (id) => request('POST', `/runs/${enc(id)}/cancel`),
  deleteRun: (id) => request('DELETE', `/runs/${enc(id)}`),
  texture: (id) => request('GET', `/runs/${enc(id)}/texture`),
  series: (id, every = 1) => request('GET', `/runs/${enc(id)}/series?every=${enc(every)}`),
  network: (id, theta = null) => request('GET', `/runs/${enc(id)}/network${theta === null ? '' : `?theta=${enc(theta)}`}`),
  clusters: (id) => request('GET', `/runs/${enc(id)}/clusters`),
  avalanches: (id) => request('GET', `/runs/${enc(id)}/avalanches`),
  textureUrl: (id) => `/runs/${enc(id)}/texture`,
  clustersUrl: (id) => `/runs/${enc(id)}/clusters`,
  dataUrl: (id) => `/runs/${enc(id)}/data.h5`,
  xdmfUrl: (id) => `/runs/${enc(id)}/data.xmf`,
  seriesCsvUrl: (id) => `/runs/${enc(id)}/series?format=csv`,
  textureCsvUrl: (id) => `/runs/${enc(id)}/texture?format=csv`,

  // Studies: a product of run-parameter axes (and explicit points), each point run for its seeds.
  listStudies({ limit = 50, pageToken = null } = {}) {
    const query = new URLSearchParams({ limit: String(limit) });
    if (pageToken) query.set('page_token', pageToken);
    return request('GET', `/studies?${query}`);
  },
  getStudy: (id) => request('GET', `/studies/${enc(id)}`),
  createStudy: (spec) => create('/studies', spec),
  cancelStudy: (id) => request('POST', `/studies/${enc(id)}/cancel`),
  deleteStudy: (id) => request('DELETE', `/studies/${enc(id)}`),
  studySummary: (id) => request('GET', `/studies/${enc(id)}/summary`),
  studySummaryUrl: (id) => `/studies/${enc(id)}/summary`,
  studyTableUrl: (id) => `/studies/${enc(id)}/runs.csv`,
};

export const FINISHED = new Set(['succeeded', 'failed', 'cancelled']);
export const ACTIVE = new Set(['queued', 'running']);
