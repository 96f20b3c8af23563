// End-to-end test of the web page (web/) against the real granular-server, in headless
// Chromium driven by playwright-core (the Debian chromium, never a downloaded browser).
//
//   node tests/e2e/page.test.mjs --server build/.../server/granular-server [--web web/]
//
// or with the environment: GRANULAR_SERVER_BIN, GRANULAR_WEB_DIR, CHROMIUM (default
// /usr/bin/chromium), E2E_SCREENSHOT_DIR (optional: full-page shots of the run view).
// ctest runs it (tests/CMakeLists.txt, test web_e2e). Exit code 77 (ctest: skipped) when
// Chromium is not installed; scripts/setup.sh installs it.
//
// It starts the server on a free port with a fresh data folder, makes two small finished runs
// through the API, then checks in the browser: no console errors, the runs table, the six
// figures of a run drawn from that run's own texture/series/network JSON, its bed before the
// tilt (solid fraction, fabric, the profile's figure) from its own resource, its critical contacts
// drawn from its /clusters JSON and the network coloured by their clusters at any snapshot
// (survey or window), a failed /clusters told in its section, and so a missing fit or theta_c;
// the overlay of the second run, launching from the form, the rain's fields shown and sent only
// with the preparation "rain", the server's 422 message next to its field, cancel and delete
// from the table; a study of four tiny runs (2 frictions x 2 seeds)
// made through the API, its view at /?study=<id> drawn from its own summary JSON (means, 95 %
// intervals as error bars, the mean curves of each point, the exponent and the peak of the
// susceptibility when it has them) with links to its runs, launching a study from the form, and
// a bad axis answered by the server's message next to the axes; and, restarted with a token and
// --reads token, the page asking for the token before it lists, opens and launches.
// Every wait is bounded; the server is killed on exit.

import { after, before, test } from 'node:test';
import assert from 'node:assert/strict';
import { spawn, execFileSync } from 'node:child_process';
import { existsSync, mkdirSync, mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { dirname, join, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const here = dirname(fileURLToPath(import.meta.url));
const repo = resolve(here, '..', '..');

function argument(name) {
  const i = process.argv.indexOf(`--${name}`);
  return i > 0 ? process.argv[i + 1] : undefined;
}

const serverBin = argument('server') || process.env.GRANULAR_SERVER_BIN;
const webDir = resolve(argument('web') || process.env.GRANULAR_WEB_DIR || join(repo, 'web'));
const chromiumPath = argument('chromium') || process.env.CHROMIUM || '/usr/bin/chromium';
const shotDir = process.env.E2E_SCREENSHOT_DIR || '';

if (!serverBin || !existsSync(serverBin)) {
  console.error(`page.test: no granular-server binary (--server or GRANULAR_SERVER_BIN): ${serverBin}`);
  process.exit(1);
}
if (!existsSync(chromiumPath)) {
  console.error(`page.test: SKIPPED, no Chromium at ${chromiumPath} (scripts/setup.sh installs it)`);
  process.exit(77);
}
if (!existsSync(join(webDir, 'vendor', 'plotly.min.js'))) {
  console.error(`page.test: ${webDir}/vendor/plotly.min.js is missing (cd web && npm ci && npm run vendor)`);
  process.exit(1);
}
// The test's own dependency, from the lockfile (npm ci works offline from npm's cache).
if (!existsSync(join(here, 'node_modules', 'playwright-core'))) {
  execFileSync('npm', ['ci', '--prefer-offline', '--no-audit', '--no-fund'], {
    cwd: here, stdio: 'inherit', timeout: 180_000,
    env: { ...process.env, PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD: '1' },
  });
}
const { chromium } = await import('playwright-core');

// ---------------------------------------------------------------------------------------------
// Helpers

const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

async function until(what, fn, timeoutMs, everyMs = 250) {
  const end = Date.now() + timeoutMs;
  let last;
  while (Date.now() < end) {
    last = await fn();
    if (last) return last;
    await sleep(everyMs);
  }
  throw new Error(`timed out after ${timeoutMs} ms waiting for ${what}`);
}

/** Arrays equal elementwise (null for null, numbers within a relative 1e-9). */
function assertClose(actual, expected, what) {
  assert.ok(Array.isArray(actual), `${what}: not an array`);
  assert.equal(actual.length, expected.length, `${what}: length`);
  for (let i = 0; i < expected.length; i += 1) {
    const a = actual[i];
    const e = expected[i];
    if (e === null || e === undefined) {
      assert.ok(a === null || a === undefined, `${what}[${i}]: ${a} instead of null`);
    } else {
      assert.ok(Math.abs(a - e) <= 1e-9 * Math.max(1, Math.abs(e)), `${what}[${i}]: ${a} instead of ${e}`);
    }
  }
}

let server = null;
let baseUrl = '';
let dataDir = '';
let profileDir = '';
let context = null;
let page = null;
const consoleErrors = [];
const pageErrors = [];
let phase = 'start';
const runs = {};

async function apiJson(method, path, body, headers = {}) {
  const response = await fetch(`${baseUrl}${path}`, {
    method,
    headers: body === undefined ? headers : { 'Content-Type': 'application/json', ...headers },
    body: body === undefined ? undefined : JSON.stringify(body),
    signal: AbortSignal.timeout(30_000),
  });
  const text = await response.text();
  return { status: response.status, body: text ? JSON.parse(text) : null, headers: response.headers };
}

async function waitFinished(id, timeoutMs) {
  return until(`run ${id} to finish`, async () => {
    const { body } = await apiJson('GET', `/runs/${id}`);
    return ['succeeded', 'failed', 'cancelled'].includes(body.status) ? body : null;
  }, timeoutMs, 500);
}

async function waitStudyFinished(id, timeoutMs) {
  return until(`study ${id} to finish`, async () => {
    const { body } = await apiJson('GET', `/studies/${id}`);
    return ['succeeded', 'failed', 'cancelled'].includes(body.status) ? body : null;
  }, timeoutMs, 500);
}

/** The server on a free port; `extraArgs` and `env` for a restart with a token. */
function startServer(extraArgs = [], env = {}) {
  if (!dataDir) dataDir = mkdtempSync(join(tmpdir(), 'granular-e2e-data-'));
  server = spawn(serverBin, ['--port', '0', '--host', '127.0.0.1', '--data', dataDir, '--web', webDir, '--workers', '2',
    ...extraArgs], { stdio: ['ignore', 'pipe', 'pipe'], env: { ...process.env, ...env } });
  let stderr = '';
  server.stderr.on('data', (chunk) => { stderr += chunk; if (stderr.length > 20000) stderr = stderr.slice(-10000); });
  return new Promise((resolvePromise, reject) => {
    const timer = setTimeout(() => reject(new Error(`the server printed no "listening on" line in 30 s: ${stderr}`)), 30_000);
    let stdout = '';
    server.stdout.on('data', (chunk) => {
      stdout += chunk;
      const match = /listening on (http:\/\/[^\s]+)/.exec(stdout);
      if (match) { clearTimeout(timer); resolvePromise(match[1].replace(/\/$/, '')); }
    });
    server.on('exit', (code) => { clearTimeout(timer); reject(new Error(`the server exited (${code}): ${stderr}`)); });
  });
}

function stopServer() {
  if (server && server.exitCode === null) server.kill('SIGKILL');
  server = null;
}
process.on('exit', stopServer);
for (const signal of ['SIGINT', 'SIGTERM']) process.on(signal, () => { stopServer(); process.exit(1); });

/** The Plotly traces of a figure div (its `data` property), as plain JSON. */
function figureData(id) {
  return page.evaluate((figureId) => {
    const div = document.getElementById(figureId);
    return div && div.data ? JSON.parse(JSON.stringify(div.data)) : null;
  }, id);
}
const trace = (data, uid) => data.find((t) => t.uid === uid);

/** The Plotly layout of a figure div, as plain JSON. */
function figureLayout(id) {
  return page.evaluate((figureId) => JSON.parse(JSON.stringify(document.getElementById(figureId).layout)), id);
}

/** The segments Fig. 6 draws for the contacts k that keep(k): two for a contact across the seam. */
function segmentCount(network, keep) {
  const { x } = network.grains;
  const { a, b } = network.contacts;
  let n = 0;
  for (let k = 0; k < a.length; k += 1) {
    if (keep(k)) n += Math.abs(x[b[k]] - x[a[k]]) > network.width / 2 ? 2 : 1;
  }
  return n;
}

// The tiny runs of before(), for the studies too.
const small = { grains: 150, width: 10, tilt_rate: 0.02, time_step: 0.02 };

/** Console errors but the HTTP answers the tests provoke (422 of the invalid forms, 401 without the
 * token, the 503 put in place of /clusters). */
const unexpectedErrors = () => consoleErrors.filter((e) => !(
  (['invalid', 'study-invalid'].includes(e.phase) && /status of 422/.test(e.text)) ||
  (e.phase === 'clusters-error' && /status of 503/.test(e.text)) ||
  (e.phase === 'token' && /status of 401/.test(e.text))));

// ---------------------------------------------------------------------------------------------

before(async () => {
  baseUrl = await startServer();
  // A small run with cycles (the oldest, so that the two below stay the newest), then two small
  // runs that finish in seconds; the second has another friction, for the overlay.
  const cycling = await apiJson('POST', '/runs', { name: 'e2e cycles', cycles: 2, ...small });
  assert.equal(cycling.status, 202, JSON.stringify(cycling.body));
  const first = await apiJson('POST', '/runs', { name: 'e2e mu 0.5', ...small });
  assert.equal(first.status, 202, JSON.stringify(first.body));
  const second = await apiJson('POST', '/runs', { name: 'e2e mu 0.3', friction: 0.3, ...small });
  assert.equal(second.status, 202, JSON.stringify(second.body));
  runs.main = await waitFinished(first.body.id, 240_000);
  runs.other = await waitFinished(second.body.id, 240_000);
  runs.cycling = await waitFinished(cycling.body.id, 240_000);
  assert.equal(runs.cycling.status, 'succeeded', JSON.stringify(runs.cycling.error));
  assert.equal(runs.main.status, 'succeeded', JSON.stringify(runs.main.error));
  assert.equal(runs.other.status, 'succeeded', JSON.stringify(runs.other.error));

  profileDir = mkdtempSync(join(tmpdir(), 'granular-e2e-chromium-'));
  context = await chromium.launchPersistentContext(profileDir, {
    executablePath: chromiumPath,
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1400, height: 1000 },
    timeout: 60_000,
  });
  context.setDefaultTimeout(30_000);
  page = context.pages()[0] || await context.newPage();
  page.on('console', (message) => {
    if (message.type() === 'error') consoleErrors.push({ phase, text: message.text() });
  });
  page.on('pageerror', (error) => pageErrors.push({ phase, text: String(error) }));
  // Nothing may come from outside the server (the page works offline).
  await context.route((url) => !url.href.startsWith(baseUrl) && !url.href.startsWith('data:'),
    (route) => { consoleErrors.push({ phase, text: `external request ${route.request().url()}` }); return route.abort(); });
});

after(async () => {
  if (context) await context.close().catch(() => {});
  stopServer();
  for (const dir of [dataDir, profileDir]) if (dir) rmSync(dir, { recursive: true, force: true });
});

test('the page loads without console errors and lists the runs, newest first', async () => {
  phase = 'load';
  await page.goto(`${baseUrl}/`, { waitUntil: 'load' });
  const row = page.locator(`#runs-body tr[data-run-id="${runs.main.id}"]`);
  await row.waitFor({ state: 'visible', timeout: 15_000 });
  assert.equal(await row.getAttribute('data-status'), 'succeeded');
  assert.match(await row.locator('td.name').innerText(), /e2e mu 0\.5/);
  // Parameters that differ from the defaults, and theta_c.
  const params = await row.locator('td.params').innerText();
  assert.match(params, /grains=150/);
  assert.match(params, /width=10/);
  assert.match(params, /tilt_rate=0\.02/);
  const thetaC = runs.main.result && runs.main.result.theta_c;
  const thetaText = await row.locator('[data-testid="run-theta-c"]').innerText();
  if (typeof thetaC === 'number') assert.equal(thetaText, `${thetaC.toFixed(2)}°`);
  const ids = await page.locator('#runs-body tr[data-run-id]').evaluateAll((rows) => rows.map((r) => r.dataset.runId));
  assert.deepEqual(ids.slice(0, 2), [runs.other.id, runs.main.id], 'newest first');
  // Every parameter of the form is prefilled with the server's default.
  const { body: defaults } = await apiJson('GET', '/params');
  // The page's parameter table (web/js/params.js) is the server's: the same fields, no more.
  const formFields = await page.locator('#launch-form [id^="param-"]').evaluateAll(
    (inputs) => inputs.map((input) => input.id.slice('param-'.length)).sort());
  assert.deepEqual(formFields, Object.keys(defaults.schema.properties).sort(), 'the form\'s fields are /params\' fields');
  for (const [name, value] of Object.entries(defaults.defaults)) {
    const input = page.locator(`#param-${name}`);
    assert.equal(await input.count(), 1, `form field ${name}`);
    const text = await input.inputValue();
    if (typeof value === 'number') assert.equal(Number(text), value, `default of ${name}`);
    else assert.equal(text, String(value), `default of ${name}`);
    assert.equal(await page.locator(`.field-error[data-field="${name}"]`).count(), 1, `error slot of ${name}`);
  }
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(consoleErrors, []);
});

test('opening a run from the table pushes /?run=<id> and draws the six figures from its data', async () => {
  phase = 'view';
  await page.locator(`#runs-body tr[data-run-id="${runs.main.id}"] a[data-action="open"]`).click();
  await page.waitForFunction(() => document.getElementById('run-view').dataset.state === 'ready', null, { timeout: 30_000 });
  assert.equal(new URL(page.url()).search, `?run=${runs.main.id}`);
  // The same page at the shared link, loaded directly.
  await page.goto(`${baseUrl}/?run=${runs.main.id}`, { waitUntil: 'load' });
  await page.waitForFunction(() => document.getElementById('run-view').dataset.state === 'ready', null, { timeout: 30_000 });

  const { body: texture } = await apiJson('GET', `/runs/${runs.main.id}/texture`);
  const every = await page.locator('#fig-series').getAttribute('data-every');
  const { body: series } = await apiJson('GET', `/runs/${runs.main.id}/series?every=${every}`);
  const { body: network } = await apiJson('GET', `/runs/${runs.main.id}/network`);

  // Fig. 1: <eta> and E_k vs theta, theta_c and the window marked.
  const fig1 = await figureData('fig-series');
  assertClose(trace(fig1, 'series-eta').x, series.theta, 'fig1 theta');
  assertClose(trace(fig1, 'series-eta').y, series.mean_eta, 'fig1 mean_eta');
  assertClose(trace(fig1, 'series-energy').y, series.kinetic_energy.map((e) => (e > 0 ? e : null)), 'fig1 E_k');
  const layout1 = await page.evaluate(() => JSON.parse(JSON.stringify(document.getElementById('fig-series').layout)));
  assert.equal(layout1.yaxis2.type, 'log');
  // The main run is made to avalanche, so that the marks below are always there to check.
  assert.equal(typeof texture.theta_c, 'number', 'the main run avalanched');
  assert.ok(layout1.shapes.some((s) => s.type === 'line' && Math.abs(s.x0 - texture.theta_c) < 1e-9), 'theta_c line');
  assert.ok(layout1.shapes.some((s) => s.type === 'rect' && Math.abs(s.x0 - texture.window[0]) < 1e-9
    && Math.abs(s.x1 - texture.window[1]) < 1e-9), 'window');

  // Fig. 2: p_xi, and the uniform distribution.
  const fig2 = await figureData('fig-pxi');
  assertClose(fig2[0].y, texture.p_xi, 'fig2 p_xi');
  assertClose(fig2[0].x, texture.xi, 'fig2 xi');
  assert.equal(trace(fig2, 'pxi-uniform').line.dash, 'dash');

  // Fig. 3: eta_phi mirrored over the full circle, gravity marked.
  const fig3 = await figureData('fig-polar');
  const polar = trace(fig3, 'polar');
  assert.equal(polar.type, 'barpolar');
  const sectors = texture.eta_polar.phi.length;
  assertClose(polar.r, [...texture.eta_polar.eta, ...texture.eta_polar.eta], 'fig3 eta');
  assertClose(polar.theta, [...texture.eta_polar.phi, ...texture.eta_polar.phi.map((p) => p + 180)], 'fig3 phi');
  assert.equal(polar.r.length, 2 * sectors);
  assert.equal(trace(fig3, 'polar-gravity').theta[0], texture.gravity_direction);

  // Fig. 4: a_xi and theta_Phi^xi, the major stress direction dashed.
  const fig4 = await figureData('fig-fabric');
  assertClose(trace(fig4, 'fabric-anisotropy').y, texture.fabric.anisotropy, 'fig4 a_xi');
  assertClose(trace(fig4, 'fabric-direction').y, texture.fabric.direction, 'fig4 theta_Phi');
  if (typeof texture.stress_direction === 'number') {
    const stress = trace(fig4, 'fabric-stress');
    assert.equal(stress.line.dash, 'dash');
    assertClose(stress.y, [texture.stress_direction, texture.stress_direction], 'fig4 stress');
  }

  // Fig. 5: F^xi and the PDF of F/F_h over C_0.05.
  const fig5 = await figureData('fig-force');
  assertClose(trace(fig5, 'force-xi').y, texture.mean_force, 'fig5 F^xi');
  assertClose(trace(fig5, 'force-pdf').y, texture.force_pdf.density, 'fig5 density');
  const edges = texture.force_pdf.edges;
  assertClose(trace(fig5, 'force-pdf').x, edges.slice(1).map((e, i) => (e + edges[i]) / 2), 'fig5 bins');

  // Fig. 6: one marker per grain, chains and mobilised contacts, minimum image at the seam.
  const fig6 = await figureData('fig-network');
  const grains = trace(fig6, 'grains');
  assert.equal(grains.x.length, network.grains.x.length);
  assert.ok(grains.x.length >= 150, 'at least the 150 free grains');
  assertClose(grains.x, network.grains.x, 'fig6 grain x');
  const layout6 = await page.evaluate(() => JSON.parse(JSON.stringify(document.getElementById('fig-network').layout)));
  assert.equal(layout6.yaxis.scaleanchor, 'x');
  const segments = (t) => {
    let n = 0;
    let longest = 0;
    for (let i = 0; i + 1 < t.x.length; i += 3) {
      n += 1;
      longest = Math.max(longest, Math.abs(t.x[i + 1] - t.x[i]));
    }
    return { n, longest };
  };
  const strong = network.contacts.force.filter((f) => f > 1).length;
  const mobilised = network.contacts.eta.filter((e) => e >= 0.95).length;
  const chains = fig6.filter((t) => String(t.uid).startsWith('chains-')).map(segments);
  const chainCount = chains.reduce((s, c) => s + c.n, 0);
  assert.ok(chainCount >= strong && chainCount <= 2 * strong, `chains: ${chainCount} segments for ${strong} contacts`);
  const black = segments(trace(fig6, 'mobilised'));
  assert.ok(black.n >= mobilised && black.n <= 2 * mobilised, `eta >= 0.95: ${black.n} segments for ${mobilised}`);
  for (const c of [...chains, black]) assert.ok(c.longest <= network.width / 2 + 1e-9, 'no segment across the bed');

  // Key numbers next to the paper's, and the downloads.
  const key = async (name) => page.locator(`[data-testid="key-${name}"]`).getAttribute('data-value');
  assert.equal(Number(await key('theta_c')), texture.theta_c);
  if (typeof texture.p_xi[0] === 'number') assert.equal(Number(await key('p_xi_0')), texture.p_xi[0]);
  if (typeof texture.groups.low_mobilisation === 'number') {
    assert.equal(Number(await key('low_mobilisation')), texture.groups.low_mobilisation);
  }
  // The solver's record: the unconverged steps as a key number, and a warning only when some.
  const result = runs.main.result;
  assert.equal(Number(await key('unconverged_steps')), result.unconverged_steps);
  assert.equal(Number(await key('precursors')), result.precursors.length);
  const warning = page.locator('[data-testid="solver-warning"]');
  assert.equal(await warning.isVisible(), result.unconverged_steps > 0);
  if (result.unconverged_steps > 0) {
    assert.match(await warning.textContent(), new RegExp(`${result.unconverged_steps} of ${result.tilt_steps} tilt steps`));
  }
  // The bed before the tilt, from the run's own result.bed.
  const { bed } = result;
  assert.equal(typeof bed.fabric, 'object', 'the bed\'s fabric measured');
  const bedValue = async (name) => Number(await page.locator(`[data-testid="bed-${name}"]`).getAttribute('data-value'));
  assert.equal(await page.locator('#bed-section').isVisible(), true);
  // The runs of the test leave the preparation to the server's default.
  assert.match(await page.locator('#bed-preparation').textContent(), /^Prepared by deposit .*, friction 0\.1\.$/);
  assert.equal(await bedValue('solid_fraction'), bed.solid_fraction);
  assert.equal(await bedValue('height'), bed.height);
  assert.equal(await bedValue('coordination'), bed.fabric.coordination);
  assert.equal(await bedValue('rattler_fraction'), bed.fabric.rattler_fraction);
  assert.equal(await bedValue('anisotropy_all'), bed.fabric.fabric_all.anisotropy);
  assert.equal(await bedValue('anisotropy_strong'), bed.fabric.fabric_strong.anisotropy);
  assert.match(await page.locator('[data-testid="bed-anisotropy_strong"]').textContent(),
    new RegExp(`\\(${bed.fabric.fabric_strong.contacts} contacts\\)$`));
  const profile = trace(await figureData('fig-bed-profile'), 'bed-profile');
  assertClose(profile.x, bed.fabric.solid_fraction_profile, 'bed profile solid fraction');
  assertClose(profile.y, bed.fabric.solid_fraction_profile.map((_, k) => (k + 0.5) * bed.fabric.layer_thickness),
    'bed profile heights');
  if (shotDir) await page.locator('#bed-section').screenshot({ path: join(shotDir, 'bed.png') });

  const h5 = await page.locator('#download-h5').getAttribute('href');
  const json = await page.locator('#download-texture').getAttribute('href');
  assert.equal(h5, `/runs/${runs.main.id}/data.h5`);
  assert.equal(json, `/runs/${runs.main.id}/texture`);
  assert.equal((await page.request.get(`${baseUrl}${h5}`)).status(), 200);
  assert.equal((await page.request.get(`${baseUrl}${json}`)).status(), 200);
  // ParaView's description and the CSV downloads: served with their types.
  for (const [testid, url, type] of [
    ['download-xdmf', `/runs/${runs.main.id}/data.xmf`, 'application/xml'],
    ['download-series-csv', `/runs/${runs.main.id}/series?format=csv`, 'text/csv'],
    ['download-texture-csv', `/runs/${runs.main.id}/texture?format=csv`, 'text/csv'],
  ]) {
    assert.equal(await page.locator(`[data-testid="${testid}"]`).getAttribute('href'), url);
    const answer = await page.request.get(`${baseUrl}${url}`);
    assert.equal(answer.status(), 200, url);
    assert.match(answer.headers()['content-type'], new RegExp(`^${type}`), url);
  }

  if (shotDir) {
    mkdirSync(shotDir, { recursive: true });
    await page.screenshot({ path: join(shotDir, 'run-view.png'), fullPage: true });
  }
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(consoleErrors, []);
});

test('a run with cycles: the hysteresis loop, the profiles and the table from its /avalanches', async () => {
  phase = 'avalanches';
  // The main run has no cycles: no section.
  await page.goto(`${baseUrl}/?run=${runs.main.id}`, { waitUntil: 'load' });
  await page.waitForFunction(() => document.getElementById('run-view').dataset.state === 'ready', null, { timeout: 30_000 });
  assert.equal(await page.locator('#avalanches-section').isVisible(), false);

  await page.goto(`${baseUrl}/?run=${runs.cycling.id}`, { waitUntil: 'load' });
  await page.waitForFunction(() => document.getElementById('run-view').dataset.state === 'ready', null, { timeout: 30_000 });
  assert.equal(await page.locator('#avalanches-section').isVisible(), true);
  const { body: doc } = await apiJson('GET', `/runs/${runs.cycling.id}/avalanches`);
  assert.ok(doc.avalanches.length >= 1, JSON.stringify(doc).slice(0, 300));
  const every = await page.locator('#fig-series').getAttribute('data-every');
  const { body: series } = await apiJson('GET', `/runs/${runs.cycling.id}/series?every=${every}`);

  // The loop: each avalanche's rise after the previous stop, and its flow down to its stop.
  const loop = await figureData('fig-hysteresis');
  let from = -Infinity;
  const profiles = await figureData('fig-profiles');
  for (const [k, a] of doc.avalanches.entries()) {
    const up = series.step.map((step, i) => [step, i]).filter(([step]) => step > from && step <= a.start_step).map(([, i]) => i);
    const down = series.step.map((step, i) => [step, i]).filter(([step]) => step > a.start_step && step <= a.stop_step).map(([, i]) => i);
    assertClose(trace(loop, `hysteresis-up-${k}`).x, up.map((i) => series.theta[i]), `rise ${k} theta`);
    assertClose(trace(loop, `hysteresis-down-${k}`).x, down.map((i) => series.theta[i]), `flow ${k} theta`);
    assertClose(trace(loop, `hysteresis-down-${k}`).y,
      down.map((i) => (series.kinetic_energy[i] > 0 ? series.kinetic_energy[i] : null)), `flow ${k} energy`);
    from = a.stop_step;
    // The profile at the peak, and the table's numbers.
    const profile = trace(profiles, `profile-peak-${k}`);
    assertClose(profile.x, a.peak_profile.vx, `profile ${k} vx`);
    assertClose(profile.y, a.peak_profile.y, `profile ${k} y`);
  }
  for (const a of doc.avalanches) {
    for (const key of ['theta_start', 'theta_stop', 'hysteresis', 'duration', 'mobilised']) {
      const cell = page.locator(`[data-testid="avalanche-${a.index}-${key}"]`);
      assert.equal(Number(await cell.getAttribute('data-value')), a[key], `${key} of avalanche ${a.index}`);
    }
  }
  assert.match(await page.locator('#avalanches-summary').textContent(), new RegExp(`^${doc.avalanches.length} of 2 avalanches`));
  if (shotDir) await page.locator('#avalanches-section').screenshot({ path: join(shotDir, 'avalanches.png') });
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(unexpectedErrors(), []);
  // Back to the main run, which the tests below read.
  await page.goto(`${baseUrl}/?run=${runs.main.id}`, { waitUntil: 'load' });
  await page.waitForFunction(() => document.getElementById('run-view').dataset.state === 'ready', null, { timeout: 30_000 });
});

test('the critical contacts: their section draws the run\'s /clusters JSON', async () => {
  phase = 'clusters';
  const id = runs.main.id;
  await page.waitForFunction((runId) => {
    const section = document.getElementById('clusters-section');
    return section.dataset.runId === runId && ['ready', 'error'].includes(section.dataset.state);
  }, id, { timeout: 60_000 });
  assert.equal(await page.locator('#clusters-section').getAttribute('data-state'), 'ready',
    await page.locator('#clusters-error').textContent());
  assert.equal(runs.main.links.clusters, `/runs/${id}/clusters`);
  assert.equal(await page.locator('#download-clusters').getAttribute('href'), `/runs/${id}/clusters`);
  const served = await apiJson('GET', `/runs/${id}/clusters`);
  assert.equal(served.status, 200, JSON.stringify(served.body));
  const clusters = served.body;
  const s = clusters.snapshots;
  // The survey's snapshots over the whole tilt and the window's below theta_c, in increasing theta.
  assert.ok(s.in_window.includes(true), 'window snapshots');
  assert.ok(s.in_window.includes(false), 'survey snapshots');
  for (let i = 1; i < s.theta.length; i += 1) assert.ok(s.theta[i] > s.theta[i - 1], 'increasing theta');

  // Figure A: the share of critical contacts and the largest cluster against theta, two y axes,
  // the window's snapshots filled and the survey's open, theta_c, the precursor bursts shaded.
  const figA = await figureData('fig-critical');
  const fraction = trace(figA, 'critical-fraction');
  const largest = trace(figA, 'critical-largest');
  assertClose(fraction.x, s.theta, 'fig-critical share theta');
  assertClose(fraction.y, s.critical_fraction, 'fig-critical share');
  assertClose(largest.x, s.theta, 'fig-critical largest theta');
  assertClose(largest.y, s.largest_contacts, 'fig-critical largest');
  assert.equal(fraction.yaxis, 'y');
  assert.equal(largest.yaxis, 'y2');
  const symbols = s.in_window.map((w) => (w ? 'circle' : 'circle-open'));
  assert.deepEqual(fraction.marker.symbol, symbols);
  assert.deepEqual(largest.marker.symbol, symbols);
  const layoutA = await figureLayout('fig-critical');
  assert.equal(layoutA.yaxis2.overlaying, 'y');
  assert.deepEqual(layoutA.shapes.filter((shape) => shape.type === 'line').map((shape) => shape.x0),
    clusters.theta_c === null ? [] : [clusters.theta_c], 'the theta_c line');
  const bursts = figA.filter((t) => String(t.uid).startsWith('critical-precursor-'));
  assert.equal(bursts.length, clusters.precursors.length, 'one shaded burst a precursor');
  clusters.precursors.forEach((p, i) => {
    const burst = trace(figA, `critical-precursor-${i}`);
    assert.equal(burst.fill, 'toself');
    assert.equal(burst.x[0], p.theta_start);
    assert.equal(burst.x[1], Math.max(p.theta_end, p.theta_start + 0.02));
    assert.ok(burst.text.includes(`peak E_k = ${p.peak_energy.toExponential(2)}`), burst.text);
    assert.ok(burst.text.includes(`energy released = ${p.energy_released.toExponential(2)}`), burst.text);
    assert.ok(burst.text.includes(`grains moved: ${p.grains_moved === null ? '—' : p.grains_moved}`), burst.text);
  });
  assert.equal(await page.locator('#precursors-body tr').count(), clusters.precursors.length, 'the precursors table');
  assert.equal(await page.locator('#precursors-empty').isVisible(), clusters.precursors.length === 0);

  // Figure B: chi against theta_c - theta (log-log) below theta_c where chi > 0, with the power
  // law over its range when there is one, else a note that says why there is none.
  const below = s.theta.map((theta, i) => ({ theta, chi: s.susceptibility[i], random: s.random_susceptibility[i] }))
    .filter((p) => clusters.theta_c !== null && p.theta < clusters.theta_c && p.chi > 0);
  const figB = await figureData('fig-susceptibility');
  const note = page.locator('#susceptibility-note');
  if (below.length > 0) {
    const points = trace(figB, 'susceptibility');
    assertClose(points.x, below.map((p) => clusters.theta_c - p.theta), 'fig-susceptibility theta_c - theta');
    assertClose(points.y, below.map((p) => p.chi), 'fig-susceptibility chi');
    // The reference of as many critical contacts placed at random, at the same slopes.
    const random = trace(figB, 'susceptibility-random');
    assertClose(random.y, below.map((p) => p.random), 'fig-susceptibility chi at random');
    const layoutB = await figureLayout('fig-susceptibility');
    assert.equal(layoutB.xaxis.type, 'log');
    assert.equal(layoutB.yaxis.type, 'log');
  } else {
    assert.equal(figB, null, 'no empty figure');
    assert.equal(await page.locator('#fig-susceptibility').isVisible(), false);
  }
  if (clusters.fit === null) {
    assert.equal(await note.isVisible(), true, 'the note says why there is no power law');
    assert.match(await note.textContent(), /No θc|No snapshot below θc|No power law fitted/);
    assert.ok(!figB || !trace(figB, 'susceptibility-fit'), 'no fitted line');
  } else {
    const { fit } = clusters;
    assert.equal(await note.isVisible(), false);
    assert.ok(fit.points >= 3 && fit.points <= below.length, `${fit.points} points of ${below.length}`);
    const line = trace(figB, 'susceptibility-fit');
    assertClose(line.x, [fit.low, fit.high], 'fit range');
    assertClose(line.y, [fit.low, fit.high].map((d) => fit.prefactor * d ** -fit.exponent), 'fitted power law');
    const text = `exponent ${fit.exponent.toFixed(2)} ± ${fit.exponent_error.toFixed(2)} over `
      + `[${fit.low.toFixed(2)}, ${fit.high.toFixed(2)}] degrees (${fit.points} points)`;
    assert.ok(line.name.includes(text), `"${text}" in "${line.name}"`);
  }

  // The run's result carries the exponent and the peak of chi, shown among the key numbers.
  const { body: run } = await apiJson('GET', `/runs/${id}`);
  assert.ok('cluster_exponent' in run.result && 'susceptibility_peak' in run.result, JSON.stringify(run.result));
  for (const name of ['cluster_exponent', 'susceptibility_peak']) {
    const cell = page.locator(`[data-testid="key-${name}"]`);
    if (run.result[name] === null) assert.equal(await cell.textContent(), '—', name);
    else assert.equal(Number(await cell.getAttribute('data-value')), run.result[name], name);
  }
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(consoleErrors, []);
});

test('the network: every snapshot offered, and its contacts coloured by critical cluster', async () => {
  phase = 'network-clusters';
  const id = runs.main.id;
  const { body: clusters } = await apiJson('GET', `/runs/${id}/clusters`);
  const { body: network } = await apiJson('GET', `/runs/${id}/network`);
  const sorted = (list) => [...list].sort((a, b) => a - b);
  const offered = await page.locator('#network-snapshot option').evaluateAll((options) => options.map((o) => Number(o.value)));
  assertClose(offered, network.snapshot_thetas, 'the snapshots offered');
  assertClose(sorted(offered), clusters.snapshots.theta, 'every snapshot (survey and window) offered');
  const { cluster } = network.contacts;
  assert.equal(cluster.length, network.contacts.a.length, 'a cluster index a contact');
  assert.equal(network.critical_xi, clusters.xi);
  // The clusters of the network are those /clusters counts at that snapshot.
  const at = clusters.snapshots.step.indexOf(network.step);
  assert.ok(at >= 0, `step ${network.step} among the snapshots`);
  assert.equal(cluster.filter((c) => c >= 0).length, clusters.snapshots.critical[at], 'critical contacts');
  assert.equal(cluster.filter((c) => c === 0).length, clusters.snapshots.largest_contacts[at], 'the largest cluster');
  assert.equal(Math.max(-1, ...cluster) + 1, clusters.snapshots.clusters[at], 'clusters');
  assert.ok(cluster.some((c) => c === 0), 'a critical cluster to colour');

  const drawn = (uid) => page.waitForFunction((wanted) => document.getElementById('run-view').dataset.state === 'ready'
    && (document.getElementById('fig-network').data || []).some((t) => t.uid === wanted), uid, { timeout: 30_000 });
  const checkClusters = async (net) => {
    const fig = await figureData('fig-network');
    const c = net.contacts.cluster;
    assert.equal(trace(fig, 'clusters-largest').x.length, 3 * segmentCount(net, (k) => c[k] === 0), 'the largest cluster');
    assert.equal(trace(fig, 'clusters-others').x.length, 3 * segmentCount(net, (k) => c[k] > 0), 'the other clusters');
    assert.equal(trace(fig, 'clusters-rest').x.length, 3 * segmentCount(net, (k) => c[k] === -1), 'not critical');
    assert.equal(trace(fig, 'mobilised'), undefined, 'no force colouring');
    assertClose(trace(fig, 'grains').x, net.grains.x, 'the grains of the snapshot');
  };
  assert.ok(trace(await figureData('fig-network'), 'mobilised'), 'coloured by force at first');
  assert.equal(await page.locator('#network-key-clusters').isVisible(), false);
  await page.locator('#network-colour').selectOption('clusters');
  await drawn('clusters-largest');
  await checkClusters(network);
  assert.equal(await page.locator('#network-key-clusters').isVisible(), true);
  assert.equal(await page.locator('#network-key-force').isVisible(), false);

  // A survey snapshot, far below theta_c, keeps the colouring.
  const survey = clusters.snapshots.theta[clusters.snapshots.in_window.indexOf(false)];
  await page.locator('#network-snapshot').selectOption(String(survey));
  await page.waitForFunction((theta) => document.getElementById('run-view').dataset.state === 'ready'
    && document.getElementById('network-theta').textContent === `θ = ${theta.toFixed(2)}°`, survey, { timeout: 30_000 });
  const { body: surveyNetwork } = await apiJson('GET', `/runs/${id}/network?theta=${survey}`);
  assertClose([surveyNetwork.theta], [survey], 'the survey snapshot shown');
  await checkClusters(surveyNetwork);

  // And back to the force chains.
  await page.locator('#network-colour').selectOption('force');
  await drawn('mobilised');
  const fig = await figureData('fig-network');
  assert.equal(trace(fig, 'clusters-largest'), undefined);
  assert.equal(await page.locator('#network-key-force').isVisible(), true);
  if (shotDir) await page.locator('#clusters-section').screenshot({ path: join(shotDir, 'clusters.png') });
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(consoleErrors, []);
});

test('a second run overlays figures 1, 2, 4 and 5', async () => {
  phase = 'overlay';
  await page.locator('#overlay-select').selectOption(runs.other.id);
  await page.waitForFunction((id) => {
    const view = document.getElementById('run-view');
    return view.dataset.state === 'ready' && view.dataset.overlayId === id;
  }, runs.other.id, { timeout: 30_000 });
  assert.match(page.url(), new RegExp(`overlay=${runs.other.id}`));
  const { body: other } = await apiJson('GET', `/runs/${runs.other.id}/texture`);
  assertClose(trace(await figureData('fig-pxi'), 'pxi-overlay').y, other.p_xi, 'overlay p_xi');
  assertClose(trace(await figureData('fig-fabric'), 'fabric-anisotropy-overlay').y, other.fabric.anisotropy, 'overlay a_xi');
  assertClose(trace(await figureData('fig-force'), 'force-xi-overlay').y, other.mean_force, 'overlay F^xi');
  assert.ok(trace(await figureData('fig-series'), 'series-eta-overlay'), 'overlay series');
  if (shotDir) await page.screenshot({ path: join(shotDir, 'run-view-overlay.png'), fullPage: true });
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(consoleErrors, []);
});

test('launching from the form adds the run to the table with its progress', async () => {
  phase = 'launch';
  await page.goto(`${baseUrl}/`, { waitUntil: 'load' });
  await page.locator('#param-name').fill('e2e from the form');
  await page.locator('#param-grains').fill('150');
  await page.locator('#param-width').fill('10');
  await page.locator('#param-tilt_rate').fill('0.02');
  await page.locator('#param-time_step').fill('0.02');
  await page.locator('#launch-submit').click();
  const row = page.locator('#runs-body tr[data-run-id]', { hasText: 'e2e from the form' });
  await row.first().waitFor({ state: 'visible', timeout: 15_000 });
  const status = await row.first().getAttribute('data-status');
  assert.ok(['queued', 'running', 'succeeded'].includes(status), status);
  if (status !== 'succeeded') {
    assert.equal(await row.first().locator('progress.run-progress').count(), 1, 'a progress bar');
  }
  const id = await row.first().getAttribute('data-run-id');
  const { body: run } = await apiJson('GET', `/runs/${id}`);
  assert.equal(run.params.grains, 150);
  assert.equal(run.params.tilt_rate, 0.02);
  // The table follows the run to its end without a reload.
  await page.waitForFunction((runId) => {
    const tr = document.querySelector(`#runs-body tr[data-run-id="${runId}"]`);
    return tr && tr.dataset.status === 'succeeded';
  }, id, { timeout: 240_000, polling: 500 });
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(consoleErrors, []);
});

test('the rain\'s fields are shown and sent only with the preparation "rain"', async () => {
  phase = 'preparation';
  await page.goto(`${baseUrl}/`, { waitUntil: 'load' });
  const { body: served } = await apiJson('GET', '/params');
  const { properties } = served.schema;
  const preparation = page.locator('#param-preparation');
  assert.deepEqual(await preparation.locator('option').evaluateAll((options) => options.map((o) => o.value)),
    properties.preparation.enum);
  assert.equal(await preparation.inputValue(), served.defaults.preparation);
  const rainFields = ['rain_intensity', 'rain_height'];
  const shown = () => Promise.all(rainFields.map((name) => page.locator(`.field[data-field-wrap="${name}"]`).isVisible()));
  assert.deepEqual(await shown(), [false, false], 'no rain fields without the rain');
  await preparation.selectOption('rain');
  assert.deepEqual(await shown(), [true, true], 'the rain fields with the rain');
  for (const name of rainFields) {
    assert.equal(Number(await page.locator(`#param-${name}`).inputValue()), properties[name].default, `default of ${name}`);
  }

  /** Launches the form as it is: the body it sent and the server's status. */
  const launch = async (name) => {
    await page.locator('#param-name').fill(name);
    for (const [field, value] of Object.entries(small)) await page.locator(`#param-${field}`).fill(String(value));
    const answered = page.waitForResponse((r) => new URL(r.url()).pathname === '/runs' && r.request().method() === 'POST');
    await page.locator('#launch-submit').click();
    const response = await answered;
    return { sent: response.request().postDataJSON(), status: response.status(), run: await response.json() };
  };
  await page.locator('#param-rain_intensity').fill('4');
  await page.locator('#param-rain_height').fill('5');
  const rain = await launch('e2e rain preparation');
  assert.equal(rain.status, 202, JSON.stringify(rain.run));
  assert.equal(rain.sent.preparation, 'rain');
  assert.equal(rain.sent.rain_intensity, 4);
  assert.equal(rain.sent.rain_height, 5);
  // The typed rain values stay in their hidden fields, but a deposit does not send them.
  await preparation.selectOption('deposit');
  assert.deepEqual(await shown(), [false, false], 'the rain fields hidden again');
  const deposit = await launch('e2e deposit preparation');
  assert.equal(deposit.status, 202, JSON.stringify(deposit.run));
  assert.equal(deposit.sent.preparation, 'deposit');
  for (const name of rainFields) assert.equal(deposit.sent[name], null, `${name} not sent with a deposit`);

  const rainRun = await waitFinished(rain.run.id, 240_000);
  const depositRun = await waitFinished(deposit.run.id, 240_000);
  assert.equal(rainRun.status, 'succeeded', JSON.stringify(rainRun.error));
  assert.equal(depositRun.status, 'succeeded', JSON.stringify(depositRun.error));
  assert.equal(rainRun.params.rain_intensity, 4);
  assert.equal(rainRun.params.rain_height, 5);
  assert.equal(depositRun.params.preparation, 'deposit');
  for (const name of rainFields) assert.ok(!(name in depositRun.params), `no ${name} in a deposit's params`);
  // Each run's bed section tells its own preparation and numbers.
  const rainTold = /^Prepared by rain .*, 4 grains per D per √\(D\/g\) from 5 D above the surface, friction 0\.1\.$/;
  for (const [run, told] of [[rainRun, rainTold], [depositRun, /^Prepared by deposit /]]) {
    await page.goto(`${baseUrl}/?run=${run.id}`, { waitUntil: 'load' });
    await page.waitForFunction((runId) => {
      const view = document.getElementById('run-view');
      return view.dataset.state === 'ready' && view.dataset.runId === runId;
    }, run.id, { timeout: 30_000 });
    assert.match(await page.locator('#bed-preparation').textContent(), told);
    assert.equal(Number(await page.locator('[data-testid="bed-solid_fraction"]').getAttribute('data-value')),
      run.result.bed.solid_fraction, `${run.params.preparation}: solid fraction`);
    assert.equal(Number(await page.locator('[data-testid="bed-coordination"]').getAttribute('data-value')),
      run.result.bed.fabric.coordination, `${run.params.preparation}: coordination`);
  }
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(unexpectedErrors(), []);
});

test('a bad value shows the server message next to its field', async () => {
  phase = 'invalid';
  const expected = await apiJson('POST', '/runs', { grains: 5 });
  assert.equal(expected.status, 422);
  const message = expected.body.errors.find((e) => e.field === 'grains').message;
  const before = (await apiJson('GET', '/runs?limit=100')).body.runs.length;
  await page.locator('#param-name').fill('e2e invalid');
  await page.locator('#param-grains').fill('5');
  await page.locator('#launch-submit').click();
  const error = page.locator('#launch-form .field-error[data-field="grains"]');
  await page.waitForFunction(() => document.querySelector('#launch-form .field-error[data-field="grains"]').textContent !== '',
    null, { timeout: 15_000 });
  assert.equal(await error.innerText(), message);
  assert.equal(await page.locator('#error-grains').innerText(), message);
  assert.ok(await page.locator('.field[data-field-wrap="grains"]').evaluate((n) => n.classList.contains('invalid')));
  assert.equal(await page.locator('#error-width').innerText(), '');
  assert.equal((await apiJson('GET', '/runs?limit=100')).body.runs.length, before, 'no run created');
  assert.deepEqual(pageErrors, []);
  // The browser logs the 422 response itself; nothing else may be logged.
  assert.deepEqual(consoleErrors.filter((e) => !(e.phase === 'invalid' && /status of 422/.test(e.text))), []);
});

test('cancel and delete from the table', async () => {
  phase = 'cancel';
  const created = await apiJson('POST', '/runs', { name: 'e2e to cancel', grains: 8000 });
  assert.equal(created.status, 202);
  const id = created.body.id;
  const row = () => page.locator(`#runs-body tr[data-run-id="${id}"]`);
  await row().waitFor({ state: 'visible', timeout: 15_000 });
  await row().locator('button[data-action="cancel"]').click();
  await page.waitForFunction((runId) => {
    const tr = document.querySelector(`#runs-body tr[data-run-id="${runId}"]`);
    return tr && tr.dataset.status === 'cancelled';
  }, id, { timeout: 60_000, polling: 250 });
  page.once('dialog', (dialog) => dialog.accept());
  await row().locator('button[data-action="delete"]').click();
  await row().waitFor({ state: 'detached', timeout: 15_000 });
  assert.equal((await apiJson('GET', `/runs/${id}`)).status, 404);
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(consoleErrors.filter((e) => !(e.phase === 'invalid' && /status of 422/.test(e.text))), []);
});

test('a failed /clusters request is told in its section, and the other figures are drawn', async () => {
  phase = 'clusters-error';
  const detail = 'e2e: the critical contacts are unavailable';
  const clustersUrl = /\/runs\/[^/?]+\/clusters(\?|$)/;
  await page.route(clustersUrl, (route) => route.fulfill({ status: 503, contentType: 'application/problem+json',
    body: JSON.stringify({ type: 'about:blank', title: 'Service Unavailable', status: 503, detail }) }));
  try {
    await page.goto(`${baseUrl}/?run=${runs.main.id}`, { waitUntil: 'load' });
    await page.waitForFunction((runId) => {
      const section = document.getElementById('clusters-section');
      return section.dataset.runId === runId && section.dataset.state === 'error';
    }, runs.main.id, { timeout: 30_000 });
    assert.equal(await page.locator('#clusters-error').textContent(), `Cannot show the critical contacts: ${detail}`);
    assert.equal(await page.locator('#clusters-figures').isVisible(), false);
    assert.equal(await page.locator('#run-view').getAttribute('data-state'), 'ready');
    assert.ok((await figureData('fig-series')).length > 0, 'Fig. 1 drawn');
    assert.ok((await figureData('fig-network')).length > 0, 'Fig. 6 drawn');
  } finally {
    await page.unroute(clustersUrl);
  }
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(unexpectedErrors(), []);
});

test('without a power law, or without theta_c, fig-susceptibility says why', async () => {
  phase = 'clusters-no-fit';
  const clustersUrl = /\/runs\/[^/?]+\/clusters(\?|$)/;
  const { body: served } = await apiJson('GET', `/runs/${runs.main.id}/clusters`);
  const below = served.snapshots.theta.filter((theta, i) => theta < served.theta_c && served.snapshots.susceptibility[i] > 0);
  assert.ok(below.length > 0, 'snapshots below theta_c with chi > 0');
  // The served document with its fit, then its theta_c, taken away.
  for (const change of [{ fit: null }, { theta_c: null, fit: null }]) {
    await page.route(clustersUrl, (route) => route.fulfill({ json: { ...served, ...change } }));
    try {
      await page.goto(`${baseUrl}/?run=${runs.main.id}`, { waitUntil: 'load' });
      await page.waitForFunction((runId) => {
        const section = document.getElementById('clusters-section');
        return section.dataset.runId === runId && section.dataset.state === 'ready';
      }, runs.main.id, { timeout: 30_000 });
    } finally {
      await page.unroute(clustersUrl);
    }
    const note = await page.locator('#susceptibility-note').textContent();
    assert.equal(await page.locator('#susceptibility-note').isVisible(), true);
    const layoutA = await figureLayout('fig-critical');
    if (change.theta_c === null) {
      assert.match(note, /^No θc/);
      assert.equal(await figureData('fig-susceptibility'), null, 'no empty figure');
      assert.equal(await page.locator('#fig-susceptibility').isVisible(), false);
      assert.deepEqual(layoutA.shapes.filter((shape) => shape.type === 'line'), [], 'no theta_c line');
    } else {
      assert.match(note, new RegExp(`^No power law fitted over the fit range .* of these ${below.length} snapshots`));
      const figB = await figureData('fig-susceptibility');
      assert.equal(trace(figB, 'susceptibility').x.length, below.length);
      assert.equal(trace(figB, 'susceptibility-fit'), undefined);
    }
  }
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(unexpectedErrors(), []);
});

/** A mean trace of a study figure against the summary: y = mean * scale, error bars = the ci95. */
function checkMeanTrace(data, uid, summary, quantity, scale) {
  const t = trace(data, uid);
  assert.ok(t, `trace ${uid}`);
  const field = summary.axes[0];
  assert.deepEqual([...t.customdata].sort((a, b) => a - b), summary.points.map((_, i) => i), `${uid}: one marker a point`);
  t.customdata.forEach((index, k) => {
    const point = summary.points[index];
    const stats = point.stats[quantity];
    const what = `${uid} at ${JSON.stringify(point.point)}`;
    assert.equal(t.x[k], point.point[field], `${what}: x`);
    if (typeof stats.mean !== 'number') {
      assert.ok(t.y[k] === null || t.y[k] === undefined, `${what}: no mean, no marker`);
      return;
    }
    assertClose([t.y[k]], [stats.mean * scale], `${what}: mean`);
    if (Array.isArray(stats.ci95)) {
      assertClose([t.error_y.array[k]], [(stats.ci95[1] - stats.mean) * scale], `${what}: upper bar`);
      assertClose([t.error_y.arrayminus[k]], [(stats.mean - stats.ci95[0]) * scale], `${what}: lower bar`);
    } else {
      // No interval (fewer than two succeeded seeds): no bar (NaN, serialised as null).
      assert.equal(t.error_y.array[k], null, `${what}: no upper bar`);
      assert.equal(t.error_y.arrayminus[k], null, `${what}: no lower bar`);
    }
  });
  assert.equal(t.error_y.type, 'data');
  assert.equal(t.error_y.symmetric, false);
  for (let k = 1; k < t.x.length; k += 1) assert.ok(t.x[k] > t.x[k - 1], `${uid}: sorted by ${field}`);
}

test('a study of tiny runs: its view draws its summary and links its runs', async () => {
  phase = 'study';
  const created = await apiJson('POST', '/studies', {
    name: 'e2e study', base: small, vary: { friction: [0.3, 0.5], seed: [1, 2] } });
  assert.equal(created.status, 202, JSON.stringify(created.body));
  const id = created.body.id;
  assert.equal(created.headers.get('location'), `/studies/${id}`);
  assert.equal(created.body.runs_total, 4);
  const study = await waitStudyFinished(id, 240_000);
  assert.equal(study.status, 'succeeded', JSON.stringify(study.counts));
  runs.study = study;

  await page.goto(`${baseUrl}/?study=${id}`, { waitUntil: 'load' });
  await page.waitForFunction((studyId) => {
    const view = document.getElementById('study-view');
    return view.dataset.state === 'ready' && view.dataset.status === 'succeeded' && view.dataset.studyId === studyId;
  }, id, { timeout: 30_000 });
  assert.equal(await page.locator('#study-title').innerText(), 'e2e study');
  assert.equal(await page.locator('#run-view').isVisible(), false, 'one view at a time');
  const { body: summary } = await apiJson('GET', `/studies/${id}/summary`);
  assert.equal(summary.study, id);
  assert.deepEqual(summary.axes, ['friction']);
  assert.equal(summary.points.length, 2);

  // theta_c and p_xi(0) (in %) against friction: the means, the 95 % intervals as error bars,
  // and every single run beside.
  const thetaFig = await figureData('fig-study-theta-c');
  checkMeanTrace(thetaFig, 'study-theta-c', summary, 'theta_c', 1);
  const single = summary.runs.filter((r) => r.status === 'succeeded' && typeof r.theta_c === 'number');
  const numeric = (a, b) => a - b;
  assertClose([...trace(thetaFig, 'study-theta-c-runs').y].sort(numeric), single.map((r) => r.theta_c).sort(numeric),
    'single runs theta_c');
  const p0Fig = await figureData('fig-study-p-xi-0');
  checkMeanTrace(p0Fig, 'study-p-xi-0', summary, 'p_xi_0', 100);
  // The mean curves p_xi(xi) and a_xi(xi), one a point, named by the point.
  const pxiFig = await figureData('fig-study-pxi');
  const axiFig = await figureData('fig-study-axi');
  summary.points.forEach((point, i) => {
    for (const [fig, key, uid] of [[pxiFig, 'p_xi_mean', 'study-pxi'], [axiFig, 'a_xi_mean', 'study-axi']]) {
      const curve = trace(fig, `${uid}-${i}`);
      if (!Array.isArray(point[key])) { assert.equal(curve, undefined, `${uid}-${i}: no curve`); continue; }
      assert.ok(curve, `${uid}-${i}`);
      assertClose(curve.y, point[key], `${uid}-${i} y`);
      assertClose(curve.x, summary.xi, `${uid}-${i} xi`);
      assert.match(curve.name, new RegExp(`friction=${point.point.friction}`));
    }
  });
  assert.ok(trace(pxiFig, 'study-pxi-uniform'), 'uniform p_xi');
  // The exponent of the susceptibility of the critical contacts and its peak, drawn like theta_c
  // and in the points table when the summary has them; neither figure nor column when not.
  for (const [quantity, uid] of [['cluster_exponent', 'study-cluster-exponent'], ['susceptibility_peak', 'study-susceptibility-peak']]) {
    const present = summary.points.some((point) => point.stats[quantity]);
    assert.equal(await page.locator(`#fig-${uid}`).isVisible(), present, `fig-${uid} shown when the summary has ${quantity}`);
    const cells = page.locator(`#study-points-body td[data-quantity="${quantity}"]`);
    assert.equal(await cells.count(), present ? summary.points.length : 0, `the ${quantity} column`);
    if (!present) continue;
    checkMeanTrace(await figureData(`fig-${uid}`), uid, summary, quantity, 1);
    for (let i = 0; i < summary.points.length; i += 1) {
      const { mean } = summary.points[i].stats[quantity];
      const cell = page.locator(`#study-points-body tr[data-point-index="${i}"] td[data-quantity="${quantity}"]`);
      assert.equal(await cell.getAttribute('data-mean'), mean === null ? '' : String(mean), `point ${i} ${quantity}`);
    }
  }

  // The points table: mean ± sd of each point, and its runs one click away.
  const pointRows = page.locator('#study-points-body tr[data-point-index]');
  assert.equal(await pointRows.count(), 2);
  for (let i = 0; i < 2; i += 1) {
    const row = page.locator(`#study-points-body tr[data-point-index="${i}"]`);
    const mean = await row.locator('td[data-quantity="theta_c"]').getAttribute('data-mean');
    assertClose([Number(mean)], [summary.points[i].stats.theta_c.mean], `point ${i} theta_c`);
    const hrefs = await row.locator('a[data-action="open-run"]').evaluateAll((as) => as.map((a) => a.getAttribute('href')));
    const expected = study.runs.filter((r) => r.point.friction === summary.points[i].point.friction).map((r) => r.links.page);
    assert.deepEqual(hrefs.sort(), expected.sort(), `point ${i} run links`);
    for (const runId of summary.points[i].run_ids) assert.ok(hrefs.includes(`/?run=${runId}`), `point ${i} links ${runId}`);
  }
  // The runs table: every run of the study, with its status and a link to its view.
  const runRows = page.locator('#study-runs-body tr[data-run-id]');
  assert.equal(await runRows.count(), 4);
  const links = await page.locator('#study-runs-body a[data-action="open-run"]')
    .evaluateAll((as) => as.map((a) => [a.dataset.runId, a.getAttribute('href')]));
  assert.deepEqual(links.map(([runId]) => runId).sort(), study.runs.map((r) => r.id).sort());
  for (const [runId, href] of links) assert.equal(href, `/?run=${runId}`);
  assert.equal(await page.locator('#study-summary-link').getAttribute('href'), `/studies/${id}/summary`);
  assert.equal(await page.locator('#study-table-link').getAttribute('href'), `/studies/${id}/runs.csv`);
  if (shotDir) {
    mkdirSync(shotDir, { recursive: true });
    await page.waitForTimeout(500);
    await page.locator('#study-view').screenshot({ path: join(shotDir, 'study-view.png') });
  }

  // A run's link opens its view (pushState), and Back returns to the study.
  const first = study.runs[0].id;
  await page.locator(`#study-points-body a[data-run-id="${first}"]`).click();
  await page.waitForFunction((runId) => {
    const view = document.getElementById('run-view');
    return view.dataset.state === 'ready' && view.dataset.runId === runId;
  }, first, { timeout: 30_000 });
  assert.equal(new URL(page.url()).search, `?run=${first}`);
  assert.equal(await page.locator('#study-view').isVisible(), false);
  await page.goBack();
  await page.waitForFunction(() => document.getElementById('study-view').dataset.state === 'ready', null, { timeout: 30_000 });
  assert.equal(new URL(page.url()).search, `?study=${id}`);
  // The study in the list, finished, with its counts.
  const row = page.locator(`#studies-body tr[data-study-id="${id}"]`);
  await row.waitFor({ state: 'visible', timeout: 15_000 });
  assert.equal(await row.getAttribute('data-status'), 'succeeded');
  assert.match(await row.locator('[data-testid="study-counts"]').innerText(), /4\/4 succeeded/);
  assert.equal(await row.locator('a[data-action="open"]').getAttribute('href'), `/?study=${id}`);
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(unexpectedErrors(), []);
});

test('a study over height with cycles draws the depth law against its summary', async () => {
  phase = 'study-depth';
  const { grains, ...bed } = small;  // the height sets the grains
  const created = await apiJson('POST', '/studies', {
    name: 'e2e depth', base: { ...bed, cycles: 1 }, vary: { height: [4, 8, 16] } });
  assert.equal(created.status, 202, JSON.stringify(created.body));
  const id = created.body.id;
  const study = await waitStudyFinished(id, 240_000);
  assert.equal(study.status, 'succeeded', JSON.stringify(study.counts));
  await page.goto(`${baseUrl}/?study=${id}`, { waitUntil: 'load' });
  await page.waitForFunction((studyId) => {
    const view = document.getElementById('study-view');
    return view.dataset.state === 'ready' && view.dataset.studyId === studyId;
  }, id, { timeout: 30_000 });
  const { body: summary } = await apiJson('GET', `/studies/${id}/summary`);
  assert.ok('depth_law' in summary, 'a study over height has a depth law');
  assert.equal(await page.locator('#figure-study-depth-law').isVisible(), true);
  const fig = await figureData('fig-study-depth-law');
  for (const [which, quantity] of [['start', 'theta_c'], ['stop', 'theta_stop']]) {
    const shown = summary.points.filter((p) => typeof p.stats[quantity].mean === 'number');
    const points = trace(fig, `study-depth-${which}`);
    assertClose(points.x, shown.map((p) => p.stats[quantity].mean), `${which} theta`);
    assertClose(points.y, shown.map((p) => p.point.height), `${which} height`);
    const fit = summary.depth_law[which];
    const curve = trace(fig, `study-depth-${which}-fit`);
    assert.equal(Boolean(curve), Boolean(fit), `${which}: a curve exactly when there is a fit`);
    if (fit) assert.match(curve.name, new RegExp(`θ1 = ${fit.theta_1.toFixed(2)}°`));
  }

  // The runs table's filter shows this study's runs only: those of GET /runs?study=.
  const { body: listed } = await apiJson('GET', `/runs?study=${id}`);
  assert.equal(listed.runs.length, 3);
  await page.locator(`#runs-study option[value="${id}"]`).waitFor({ state: 'attached', timeout: 15_000 });
  await page.locator('#runs-study').selectOption(id);
  await page.waitForFunction((ids) => {
    const rows = [...document.querySelectorAll('#runs-body tr[data-run-id]')].map((tr) => tr.dataset.runId);
    return rows.length === ids.length && rows.every((r, i) => r === ids[i]);
  }, listed.runs.map((r) => r.id), { timeout: 15_000 });
  await page.locator('#runs-study').selectOption('');
  await page.waitForFunction((n) => document.querySelectorAll('#runs-body tr[data-run-id]').length > n, 3,
    { timeout: 15_000 });
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(unexpectedErrors(), []);
});

test('launching a study from the form adds it to the list, which follows it to its end', async () => {
  phase = 'study-launch';
  await page.goto(`${baseUrl}/`, { waitUntil: 'load' });
  await page.locator('#study-name').fill('e2e study from the form');
  await page.locator('#study-axes').fill('friction: 0.3, 0.4');
  await page.locator('#study-base summary').click();
  for (const [name, value] of Object.entries(small)) await page.locator(`#study-param-${name}`).fill(String(value));
  await page.locator('#study-submit').click();
  const row = page.locator('#studies-body tr[data-study-id]', { hasText: 'e2e study from the form' });
  await row.first().waitFor({ state: 'visible', timeout: 15_000 });
  const id = await row.first().getAttribute('data-study-id');
  assert.equal(await page.locator('#study-status a').getAttribute('href'), `/?study=${id}`);
  const { body: study } = await apiJson('GET', `/studies/${id}`);
  assert.equal(study.name, 'e2e study from the form');
  assert.deepEqual(study.spec.vary, { friction: [0.3, 0.4] });
  for (const [name, value] of Object.entries(small)) assert.equal(study.spec.base[name], value, `base.${name}`);
  assert.equal(study.runs_total, 2);
  await page.waitForFunction((studyId) => {
    const tr = document.querySelector(`#studies-body tr[data-study-id="${studyId}"]`);
    return tr && tr.dataset.status === 'succeeded';
  }, id, { timeout: 240_000, polling: 500 });
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(unexpectedErrors(), []);
});

test('a bad axis shows the server message next to the axes', async () => {
  phase = 'study-invalid';
  const body = { name: 'e2e bad axis', base: small, vary: { friction: [5] } };
  const expected = await apiJson('POST', '/studies', body);
  assert.equal(expected.status, 422, JSON.stringify(expected.body));
  const messages = expected.body.errors.filter((e) => e.field === 'vary' || e.field.startsWith('vary')).map((e) => e.message);
  assert.ok(messages.length > 0, JSON.stringify(expected.body.errors));
  const before = (await apiJson('GET', '/studies?limit=100')).body.studies.length;
  // The form still holds the base of the last launch.
  await page.locator('#study-name').fill(body.name);
  await page.locator('#study-axes').fill('friction: 5');
  await page.locator('#study-submit').click();
  await page.waitForFunction(() => document.querySelector('#study-form .field-error[data-study-field="vary"]').textContent !== '',
    null, { timeout: 15_000 });
  const shown = await page.locator('#study-axes-error').innerText();
  for (const message of messages) assert.ok(shown.includes(message), `"${message}" in "${shown}"`);
  assert.ok(await page.locator('.field[data-field-wrap="vary"]').evaluate((n) => n.classList.contains('invalid')));
  assert.equal(await page.locator('#study-error-name').innerText(), '');
  assert.equal((await apiJson('GET', '/studies?limit=100')).body.studies.length, before, 'no study created');
  assert.deepEqual(pageErrors, []);
  assert.deepEqual(unexpectedErrors(), []);
});

test('with --token and --reads token the page asks for the token, then lists, opens and launches', async () => {
  phase = 'token';
  const token = 'e2e-page-secret';
  // The page polls the run list: leave it first, or its next poll goes to the old port.
  await page.goto('about:blank');
  stopServer();
  baseUrl = await startServer(['--reads', 'token'], { GRANULAR_TOKEN: token });
  assert.equal((await apiJson('GET', '/runs')).status, 401);
  await page.goto(`${baseUrl}/`, { waitUntil: 'load' });
  await page.locator('#token-wrap').waitFor({ state: 'visible', timeout: 15_000 });
  await page.waitForFunction(() => /API token/.test(document.getElementById('runs-error').textContent),
    null, { timeout: 15_000 });
  await page.locator('#api-token').fill(token);
  await page.locator('#api-token').dispatchEvent('change');
  const row = page.locator(`#runs-body tr[data-run-id="${runs.main.id}"]`);
  await row.waitFor({ state: 'visible', timeout: 15_000 });
  assert.equal(await page.locator('#runs-error').textContent(), '');
  await row.locator('a[data-action="open"]').click();
  await page.waitForFunction(() => document.getElementById('run-view').dataset.state === 'ready', null, { timeout: 30_000 });

  await page.locator('#param-name').fill('e2e with the token');
  await page.locator('#param-grains').fill('150');
  await page.locator('#param-width').fill('10');
  await page.locator('#param-tilt_rate').fill('0.02');
  await page.locator('#param-time_step').fill('0.02');
  await page.locator('#launch-submit').click();
  const launched = await until('the run launched with the token', async () => {
    const { body } = await apiJson('GET', '/runs?limit=100', undefined, { Authorization: `Bearer ${token}` });
    return body.runs.find((run) => run.name === 'e2e with the token');
  }, 30_000);
  await page.locator(`#runs-body tr[data-run-id="${launched.id}"]`).waitFor({ state: 'visible', timeout: 15_000 });
  assert.deepEqual(pageErrors, []);
  // The browser logs the 401 answers that made the page ask for the token; nothing else.
  assert.deepEqual(unexpectedErrors(), []);
});
