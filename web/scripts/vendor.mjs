// Copies the pinned Plotly bundle (package-lock.json) from node_modules into web/vendor/, the
// copy that index.html loads: the page never fetches anything from a CDN and works offline.
// Run from web/: `npm ci && npm run vendor`.
import { copyFileSync, mkdirSync, readFileSync } from 'node:fs';
import { dirname, join } from 'node:path';
import { fileURLToPath } from 'node:url';

const web = join(dirname(fileURLToPath(import.meta.url)), '..');
const source = join(web, 'node_modules', 'plotly.js-dist-min');
const target = join(web, 'vendor');
mkdirSync(target, { recursive: true });
copyFileSync(join(source, 'plotly.min.js'), join(target, 'plotly.min.js'));
copyFileSync(join(source, 'LICENSE'), join(target, 'plotly.LICENSE'));
const { version } = JSON.parse(readFileSync(join(source, 'package.json'), 'utf8'));
console.log(`vendored plotly.js-dist-min ${version} into ${target}`);
