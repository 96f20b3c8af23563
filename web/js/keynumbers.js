// The run's key numbers beside the paper's (Staron & Radjai 2005, SPEC section 3).

const finite = (v) => typeof v === 'number' && Number.isFinite(v);

/** The first defined value among dotted paths of obj ('bed.solid_fraction'). */
function pick(obj, paths) {
  for (const path of paths) {
    let v = obj;
    for (const key of path.split('.')) v = v && typeof v === 'object' ? v[key] : undefined;
    if (v !== undefined && v !== null) return v;
  }
  return null;
}

function peakDirection(polar) {
  if (!polar || !Array.isArray(polar.eta)) return null;
  let best = -1;
  let at = null;
  polar.eta.forEach((eta, i) => {
    if (finite(eta) && eta > best) { best = eta; at = polar.phi[i]; }
  });
  return at;
}

const pct = (v) => (finite(v) ? `${(100 * v).toFixed(1)} %` : '—');
const deg = (v) => (finite(v) ? `${v >= 0 ? '+' : ''}${v.toFixed(1)}°` : '—');
const num = (digits) => (v) => (finite(v) ? v.toFixed(digits) : '—');

/** Rows: [key, quantity, value, display, paper]. */
export function keyNumbers(run, texture) {
  const result = (run && run.result) || {};
  const fabric = texture.fabric || {};
  const a0 = fabric.anisotropy ? fabric.anisotropy[0] : null;
  const aAll = texture.fabric_all ? texture.fabric_all.anisotropy : null;
  const amin = texture.anisotropy_min || {};
  const groups = texture.groups || {};
  const rows = [
    ['theta_c', 'onset slope θc', texture.theta_c ?? result.theta_c, deg, '≈ 20°'],
    ['window', 'averaging window', null, () => (Array.isArray(texture.window) && finite(texture.window[0])
      ? `[${texture.window[0].toFixed(2)}°, ${texture.window[1].toFixed(2)}°]` : '—'), '[θc − 3°, θc]'],
    ['solid_fraction', 'solid fraction of the bed',
      pick(result, ['solid_fraction', 'bed.solid_fraction', 'bed_report.solid_fraction']), num(3), '0.82'],
    ['contacts', 'contacts pooled (snapshots)', texture.contacts,
      (v) => (finite(v) ? `${v} (${texture.snapshots ?? '?'})` : '—'), '—'],
    ['mean_eta', '⟨η⟩ over the window', texture.mean_eta, num(3), '—'],
    ['p_xi_0', 'p_ξ at ξ → 0', texture.p_xi ? texture.p_xi[0] : null, pct, '18 %'],
    ['a_0', 'a_ξ at ξ → 0', a0, num(3), '0.75'],
    ['a_all', 'a of all contacts', aAll, num(3), '≈ 0.25 (a_0 / 3)'],
    ['a_ratio', 'a_0 / a_all', finite(a0) && finite(aAll) && aAll > 0 ? a0 / aAll : null, num(2), '≈ 3'],
    ['a_min', 'min a_ξ (at ξ)', amin.value,
      (v) => (finite(v) ? `${v.toFixed(3)} (ξ = ${finite(amin.xi) ? amin.xi.toFixed(2) : '?'})` : '—'), '≈ 0 near ξ ≈ 0.7'],
    ['fabric_direction_0', 'fabric direction θ_Φ at ξ → 0', fabric.direction ? fabric.direction[0] : null, deg, '≈ +40°'],
    ['stress_direction', 'major stress direction', texture.stress_direction, deg, '≈ −50°'],
    ['gravity_direction', 'gravity direction', texture.gravity_direction, deg, '−70° (at θ = 20°)'],
    ['polar_peak', 'peak of η_φ', peakDirection(texture.eta_polar), deg, '≈ +25°'],
    ['weak_fraction_c005', 'C_0.05 with F/F_h < 1 (weak)', texture.weak_fraction_c005, pct, '90 %'],
    ['very_weak_fraction_c005', 'C_0.05 with F/F_h ≤ 0.25', texture.very_weak_fraction_c005, pct, 'most'],
    ['strong_fraction', 'all contacts with F/F_h > 1 (strong)', texture.strong_fraction, pct, '—'],
    ['low_mobilisation', 'contacts with ξ → 1 (low mobilisation)', groups.low_mobilisation, pct, '40 %'],
    ['high_mobilisation', 'contacts with ξ → 0 (high mobilisation)', groups.high_mobilisation, pct, '—'],
    ['precursors', 'precursor episodes before θc', Array.isArray(result.precursors) ? result.precursors.length : null,
      (v) => (finite(v) ? String(v) : '—'), 'activity a few degrees before θc'],
    ['cluster_exponent', 'exponent γ of χ ∝ (θc − θ)^−γ', result.cluster_exponent, num(2), '—'],
    ['susceptibility_peak', 'peak susceptibility χ (contacts)', result.susceptibility_peak, num(2), '—'],
    ['tilt_rate_per_time', 'tilt rate in physical time', result.tilt_rate_per_time,
      (v) => (finite(v) ? `${v.toFixed(3)}° per √(D/g)` : '—'), '10⁻³° per step'],
    ['unconverged_steps', 'tilt steps at the sweep cap', result.unconverged_steps,
      (v) => (finite(v) ? `${v} of ${result.tilt_steps ?? '?'}` : '—'), '—'],
    ['includes_base_contacts', 'base contacts included', texture.includes_base_contacts,
      (v) => (v === true ? 'yes' : v === false ? 'no' : '—'), '—'],
  ];
  return rows.map(([key, quantity, value, format, paper]) => ({ key, quantity, value, text: format(value), paper }));
}

export function renderKeyNumbers(tbody, run, texture) {
  tbody.replaceChildren();
  for (const row of keyNumbers(run, texture)) {
    const tr = document.createElement('tr');
    tr.dataset.key = row.key;
    const q = document.createElement('th');
    q.scope = 'row';
    q.textContent = row.quantity;
    const v = document.createElement('td');
    v.className = 'num';
    v.setAttribute('data-testid', `key-${row.key}`);
    if (finite(row.value)) v.dataset.value = String(row.value);
    v.textContent = row.text;
    const p = document.createElement('td');
    p.className = 'paper';
    p.textContent = row.paper;
    tr.append(q, v, p);
    tbody.append(tr);
  }
}
