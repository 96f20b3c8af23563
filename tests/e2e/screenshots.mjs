// Screenshots of the page on one run, for docs/: the whole run view, each figure (the paper's
// six, fig-critical and fig-susceptibility of its critical contacts) and the network coloured by
// critical cluster (fig-network-clusters.png); and, with --study, the view of a finished study
// (study-view.png).
//   node tests/e2e/screenshots.mjs --url 'http://127.0.0.1:8080/?run=<id>' --out docs/img
//   node tests/e2e/screenshots.mjs --study 'http://127.0.0.1:8080/?study=<id>' --out docs/img
// (both options together make both sets).
// Uses the Debian Chromium (/usr/bin/chromium, or CHROMIUM) through playwright-core from this
// folder's lockfile (`npm ci` here first).
import { mkdirSync } from 'node:fs';
import { mkdtempSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';
import { chromium } from 'playwright-core';

const argument = (name) => {
  const index = process.argv.indexOf(`--${name}`);
  return index > 0 ? process.argv[index + 1] : undefined;
};
const url = argument('url');
const studyUrl = argument('study');
const out = argument('out') || 'docs/img';
if (!url && !studyUrl) {
  console.error('usage: node screenshots.mjs [--url RUN_URL] [--study STUDY_URL] [--out DIR]');
  process.exit(2);
}
mkdirSync(out, { recursive: true });

const context = await chromium.launchPersistentContext(
  mkdtempSync(join(tmpdir(), 'granular-shots-')), {
    executablePath: process.env.CHROMIUM || '/usr/bin/chromium',
    headless: true,
    args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
      '--disable-background-networking', '--disable-component-update', '--disable-sync'],
    viewport: { width: 1400, height: 1000 },
  });
const page = context.pages()[0] || await context.newPage();
if (url) {
  await page.goto(url);
  // Every figure drawn: each Plotly div has its data.
  await page.waitForFunction(() => ['fig-series', 'fig-pxi', 'fig-polar', 'fig-fabric', 'fig-force',
    'fig-network'].every((id) => document.getElementById(id)?.data?.length > 0), null,
  { timeout: 120_000 });
  // ...and the critical contacts, which come later (the server computes them over every snapshot).
  await page.waitForFunction(() => document.getElementById('clusters-section')?.dataset.state === 'ready', null,
    { timeout: 300_000 });
  await page.waitForTimeout(1500);
  await page.screenshot({ path: join(out, 'run-view.png'), fullPage: true });
  // fig-susceptibility's figure holds its note when there is no power law to draw.
  for (const id of ['fig-series', 'fig-pxi', 'fig-polar', 'fig-fabric', 'fig-force', 'fig-network', 'fig-critical',
    'fig-susceptibility']) {
    const figure = page.locator(`#${id}`).locator('xpath=..');
    await figure.screenshot({ path: join(out, `${id}.png`) });
  }
  await page.locator('#network-colour').selectOption('clusters');
  await page.waitForFunction(() => document.getElementById('run-view').dataset.state === 'ready'
    && document.getElementById('fig-network').data.some((t) => t.uid === 'clusters-largest'), null, { timeout: 60_000 });
  await page.waitForTimeout(1000);
  await page.locator('#fig-network').locator('xpath=..').screenshot({ path: join(out, 'fig-network-clusters.png') });
}
if (studyUrl) {
  await page.goto(studyUrl);
  // The study's summary drawn (the view is ready), then the view alone.
  await page.waitForFunction(() => document.getElementById('study-view')?.dataset.state === 'ready', null,
    { timeout: 120_000 });
  await page.waitForTimeout(1500);
  await page.locator('#study-view').screenshot({ path: join(out, 'study-view.png') });
}
await context.close();
console.log(`screenshots in ${out}`);
