// The run parameters of POST /runs: names, defaults, ranges and units.
//
// Source: api/include/nscd/api/run_params.hpp and api/src/run_params.cpp (struct RunParams and
// its kFields table). The page carries this copy for its labels and groups, and as a fallback;
// at start it reads GET /params ({defaults, schema}, the server's own default_params_json() and
// params_schema_json()) and takes the defaults, bounds and any field it does not know from
// there (applyServerParams). The ranges are only hints: the form sends what the user typed and
// shows the server's 422 messages next to the fields they name.

/** @typedef {{name: string, type: 'string'|'integer'|'number'|'enum', default: any,
 *   range?: string, unit?: string, label: string, help: string, options?: string[],
 *   group: string, onlyWith?: Object<string, string>}} ParamSpec
 * onlyWith: the field applies only when these other fields have these values (the server
 * refuses it otherwise), e.g. {preparation: 'rain'}. */

/** @type {ParamSpec[]} */
export const PARAMS = [
  { name: 'name', type: 'string', default: '', group: 'Run', label: 'Name',
    range: 'at most 200 characters', help: 'Free label of the run.' },
  { name: 'seed', type: 'integer', default: 1, group: 'Run', label: 'Seed',
    range: '[0, 2^53]', help: 'Seed of the bed and of the shuffled sweep order.' },

  { name: 'grains', type: 'integer', default: 8000, group: 'Bed', label: 'Grains',
    range: '[10, 20000]', help: 'Free grains of the bed. Paper: 8000. Not sent when a height is given.' },
  { name: 'height', type: 'number', default: 0, group: 'Bed', label: 'Or height', unit: 'D',
    range: '0 or [2, 200]', help: 'The bed\'s depth instead of its grains: about 0.818 height × width / (π⟨d²⟩/4) grains at the width. 0: the grains set the bed.' },
  { name: 'size_ratio', type: 'number', default: 1.5, group: 'Bed', label: 'Size ratio',
    range: '[1, 3]', help: 'd_max / d_min. Paper: 1.5.' },
  { name: 'width', type: 'number', default: 200, group: 'Bed', label: 'Width', unit: 'D',
    range: '[4, 400]', help: 'Periodic width of the bed. Paper: 200 D.' },
  { name: 'preparation', type: 'enum', default: 'deposit', group: 'Bed', label: 'Preparation',
    options: ['lattice_drop', 'rain', 'deposit'],
    help: 'How the bed is made: lattice_drop (the grains dropped at once from a loose lattice just above the base), rain (grains entering one by one at random x, above the growing surface) or deposit (each grain at its lowest stable place on the surface, then settled).' },
  { name: 'rain_intensity', type: 'number', default: 1, group: 'Bed', label: 'Rain intensity',
    unit: 'grains / D / √(D/g)', range: '[0.01, 100]', onlyWith: { preparation: 'rain' },
    help: 'Rain only: grains entering per D of width per √(D/g); the rain, grains / (intensity × width), lasts at most 5000 √(D/g).' },
  { name: 'rain_height', type: 'number', default: 10, group: 'Bed', label: 'Rain height', unit: 'D',
    range: '[1, 100]', onlyWith: { preparation: 'rain' },
    help: 'Rain only: height above the growing surface at which a grain enters, at rest.' },
  { name: 'preparation_friction', type: 'number', default: 0.1, group: 'Bed',
    label: 'Preparation friction', range: '[0, 2]',
    help: 'Friction of the preparation, of every protocol: the fall and the settling (0.1 gives the lattice drop solid fraction 0.82).' },
  { name: 'preparation_tolerance', type: 'number', default: 1e-3, group: 'Bed',
    label: 'Preparation tolerance', range: '[1e-8, 1e-1]',
    help: 'Gauss–Seidel tolerance of the preparation (for the lattice drop, 1e-3 gives the packing of 1e-4 at a fifth of the cost).' },
  { name: 'bed', type: 'string', default: '', group: 'Bed', label: 'Uploaded bed',
    range: 'empty or 16 hex digits',
    help: 'Id of a bed uploaded with POST /beds, tilted instead of a prepared one (seed, grains, size ratio, width and the preparation fields are then not used).' },
  { name: 'settle_energy', type: 'number', default: 1e-7, group: 'Bed', label: 'Rest energy',
    unit: 'm g D', range: '(0, 1e-3]',
    help: 'The bed is at rest when the mean kinetic energy per grain stays below this.' },
  { name: 'settle_time', type: 'number', default: 1, group: 'Bed', label: 'Rest time',
    unit: '√(D/g)', range: '(0, 100]', help: 'How long the energy must stay below the rest energy.' },

  { name: 'friction', type: 'number', default: 0.5, group: 'Tilt', label: 'Friction μ',
    range: '[0, 2]', help: 'Coulomb friction during the tilt. Paper: 0.5.' },
  { name: 'tilt_rate', type: 'number', default: 1e-3, group: 'Tilt', label: 'Tilt rate',
    unit: '° / step', range: '(0, 0.05]',
    help: 'Tilt per step; (theta_max − theta_start) / tilt_rate ≤ 2e6. Paper: 1e-3.' },
  { name: 'theta_start', type: 'number', default: 0, group: 'Tilt', label: 'θ start',
    unit: '°', range: '[0, 60)', help: 'Slope at the start of the tilt.' },
  { name: 'theta_max', type: 'number', default: 40, group: 'Tilt', label: 'θ max', unit: '°',
    range: '(theta_start, 80]', help: 'Slope at which the run stops without an avalanche.' },
  { name: 'window', type: 'number', default: 3, group: 'Tilt', label: 'Window Δθ', unit: '°',
    range: '(0, 20]', help: 'Averaging window [θc − window, θc]. Paper: 3.' },
  { name: 'snapshot_every', type: 'number', default: 0.1, group: 'Tilt',
    label: 'Snapshot every', unit: '°', range: '[tilt_rate, window]',
    help: 'Tilt between two contact snapshots.' },
  { name: 'survey_every', type: 'number', default: 0.5, group: 'Tilt', label: 'Survey every',
    unit: '°', range: '[0, 80]',
    help: 'Tilt between two snapshots kept over the whole tilt, for the critical contacts’ clusters; rounded to a multiple of snapshot_every (at least one); 0: none.' },
  { name: 'critical_xi', type: 'number', default: 0, group: 'Tilt', label: 'Critical ξ',
    range: '[0, 1]', help: 'Critical contacts of the cluster analysis: η ≥ 1 − ξ.' },
  { name: 'series_every', type: 'integer', default: 1, group: 'Tilt', label: 'Series every',
    unit: 'steps', range: '[1, 10000]', help: 'Steps between two recorded series points.' },

  { name: 'time_step', type: 'number', default: 0.0031, group: 'Solver', label: 'Time step h',
    unit: '√(D/g)', range: '(0, 0.1]',
    help: 'Time step of the Moreau–Jean scheme; with the tilt rate it sets the tilt per unit of physical time.' },
  { name: 'tolerance', type: 'number', default: 3e-4, group: 'Solver', label: 'Tolerance',
    range: '[1e-8, 1e-1]', help: 'Relative tolerance of the Gauss–Seidel solver in the relaxation and the tilt.' },
  { name: 'snapshot_tolerance', type: 'number', default: 1e-4, group: 'Solver',
    label: 'Snapshot tolerance', range: '[1e-8, 1e-1]',
    help: 'Tolerance of the steps whose contacts are kept: the snapshots the texture is measured on. Not below the tolerance: off.' },
  { name: 'episode_tolerance', type: 'number', default: 1e-3, group: 'Solver',
    label: 'Episode tolerance', range: '[1e-8, 1e-1]',
    help: 'Tolerance while the bed moves (energy above the onset energy); an episode that dies is rerun at the tolerance, so only the avalanche past θc uses it. Not above the tolerance: off.' },
  { name: 'max_iterations', type: 'integer', default: 2000, group: 'Solver',
    label: 'Max iterations', unit: 'sweeps', range: '[1, 100000]',
    help: 'Cap on Gauss–Seidel sweeps per step.' },
  { name: 'check_every', type: 'integer', default: 5, group: 'Solver', label: 'Check every',
    unit: 'sweeps', range: '[1, max_iterations]', help: 'Sweeps between convergence checks.' },
  { name: 'sweep_order', type: 'enum', default: 'ordered', group: 'Solver',
    label: 'Sweep order', options: ['ordered', 'shuffled'],
    help: 'Order in which Gauss–Seidel visits the contacts.' },
  { name: 'convergence_norm', type: 'enum', default: 'qm16', group: 'Solver',
    label: 'Convergence norm', options: ['quad', 'qm16'],
    help: 'LMGC90\'s Quad, or QM/16 (Quad and a bound on the largest change).' },
  { name: 'solver', type: 'enum', default: 'nlgs', group: 'Solver',
    label: 'Solver', options: ['nlgs', 'nncg'],
    help: 'The tilt\'s solver: nonlinear Gauss–Seidel, or the same sweeps each followed by a nonsmooth nonlinear conjugate gradient step (ordered sweeps only). The bed is prepared by nlgs.' },

  { name: 'onset_energy', type: 'number', default: 1e-3, group: 'Onset',
    label: 'Motion energy', unit: 'm g D', range: '(0, 1]',
    help: 'Mean kinetic energy per grain whose crossings start and end an episode of motion; θc is where the avalanche\'s episode began.' },
  { name: 'onset_flow_energy', type: 'number', default: 1e-2, group: 'Onset',
    label: 'Flow energy', unit: 'm g D', range: '(onset_energy, 10]',
    help: 'The episode is the avalanche once the energy stays above this for the persistence time.' },
  { name: 'onset_persistence_time', type: 'number', default: 1, group: 'Onset',
    label: 'Persistence', unit: '√(D/g)', range: '[0, 100]',
    help: 'How long the energy must stay above the flow energy.' },
  { name: 'onset_run_past_time', type: 'number', default: 0.5, group: 'Onset',
    label: 'Run past onset', unit: '√(D/g)', range: '[0, 100]',
    help: 'Time recorded after the onset is confirmed.' },

  { name: 'cycles', type: 'integer', default: 0, group: 'Cycles', label: 'Avalanches to arrest',
    range: '[0, 20]',
    help: 'After each onset the slope is held, tilted back until the bed is at rest (θ stop), then tilted up again, for this many avalanches. 0: the run ends after the onset.' },
  { name: 'hold_time', type: 'number', default: 0, group: 'Cycles', label: 'Hold after onset',
    unit: '√(D/g)', range: '[0, 1000]', help: 'Time the slope is held after each onset before tilting back.' },
  { name: 'tilt_back_rate', type: 'number', default: 0, group: 'Cycles', label: 'Tilt back rate',
    unit: '°/step', range: '[0, 0.05]', help: 'Tilt per step of the tilt back after each onset; 0: the tilt rate. θ stop lags the arrest by the turn made while the flow decays.' },
  { name: 'arrest_time_max', type: 'number', default: 300, group: 'Cycles', label: 'Arrest limit',
    unit: '√(D/g)', range: '(0, 3000]', help: 'An avalanche not at rest this long after its start ends the run.' },
];

/** The defaults, keyed by name (RunParams{} of run_params.hpp; updated from GET /params). */
export const DEFAULTS = Object.fromEntries(PARAMS.map((p) => [p.name, p.default]));

function schemaRange(property) {
  const low = property.exclusiveMinimum ?? property.minimum;
  const high = property.exclusiveMaximum ?? property.maximum;
  if (low === undefined || high === undefined) return null;
  const open = property.exclusiveMinimum !== undefined ? '(' : '[';
  const close = property.exclusiveMaximum !== undefined ? ')' : ']';
  return `${open}${low}, ${high}${close}`;
}

/**
 * Takes the server's defaults and schema (GET /params: {defaults, schema}) over the embedded
 * copy: the same fields, in the same order, plus any field the page does not know yet.
 */
export function applyServerParams(document) {
  if (!document || typeof document !== 'object') return;
  const defaults = document.defaults || {};
  const properties = (document.schema && document.schema.properties) || {};
  for (const [name, property] of Object.entries(properties)) {
    let spec = PARAMS.find((p) => p.name === name);
    if (!spec) {
      const type = Array.isArray(property.enum) ? 'enum' : property.type === 'integer' ? 'integer'
        : property.type === 'number' ? 'number' : 'string';
      spec = { name, type, default: property.default ?? null, group: 'Other', label: name, help: property.description || '' };
      if (type === 'enum') spec.options = property.enum;
      PARAMS.push(spec);
    }
    if (property.default !== undefined) spec.default = property.default;
    if (property.description) spec.help = property.description;
    if (property['x-unit'] && !spec.unit) spec.unit = property['x-unit'];
    // The embedded hints also name the cross-field bounds (theta_start, window, ...): the
    // schema's bounds are only used for a field the page does not know.
    const range = schemaRange(property);
    if (range && !spec.range) spec.range = range;
  }
  for (const [name, value] of Object.entries(defaults)) {
    const spec = PARAMS.find((p) => p.name === name);
    if (spec) spec.default = value;
  }
  for (const spec of PARAMS) DEFAULTS[spec.name] = spec.default;
}

/** Parameters of `params` that differ from the defaults (the name excluded), as [name, value]. */
export function changedParams(params) {
  if (!params) return [];
  const out = [];
  for (const spec of PARAMS) {
    if (spec.name === 'name') continue;
    const value = params[spec.name];
    if (value === undefined || value === null) continue;
    const def = spec.default;
    const same = typeof def === 'number'
      ? Math.abs(Number(value) - def) <= 1e-12 * Math.max(1, Math.abs(def))
      : value === def;
    if (!same) out.push([spec.name, value]);
  }
  return out;
}

/** Whether the field of `spec` applies when the fields have `values` (by name): its onlyWith. */
export function applies(spec, values) {
  return Object.entries(spec.onlyWith || {}).every(([name, wanted]) => values[name] === wanted);
}
