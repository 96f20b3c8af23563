#!/usr/bin/env python3
"""Redraw Figs. 2 and 4 of Staron & Radjai (2005) from a run's HDF5 file, and check them.

Reads the raw contact snapshots of the averaging window (/snapshots/<step>, SPEC section 5),
recomputes from them, as the service's texture analysis does (core/src/analysis/texture.cpp):

  Fig. 2   p_xi = N_xi / N_c, the share of the contacts with eta >= 1 - xi,
  Fig. 4a  a_xi = 2 (lambda1 - lambda2) of the partial fabric tensor of those contacts,
  Fig. 4b  its major direction theta_Phi^xi, with the major stress direction,

and the mean depth-normalised force F^xi (Fig. 5a), draws Figs. 2 and 4, and compares every
number with the texture document the service served: a JSON file (GET /runs/{id}/texture,
as run_service.py saves it) or, by default, the /texture group of the same file.

Exit status: 0 when the largest difference is within --tolerance, 1 when it is not, 2 when
the file cannot be read.
"""

import argparse
import json
import sys
from pathlib import Path

import h5py
import matplotlib

matplotlib.use("Agg")  # headless: draws to a file, needs no display
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

# The settings of the analysis (TextureSettings, core/include/nscd/analysis/texture.hpp). The
# service analyses every run with these defaults; the file records only whether base contacts
# count, so the rest are copied here.
THRESHOLD_TOLERANCE = 1e-9  # C_xi = {eta >= 1 - xi - 1e-9}: a contact "on" the cone counts
XI_COUNT = 101  # xi = 0, 0.01, ..., 1
LAYER_THICKNESS = 1.0  # depth layers (in D) over which F_h is the mean normal force
SURFACE_COLUMN_WIDTH = 2.0  # columns (in D) in which the local free surface is found
WINDOW_MARGIN = 1e-9  # a snapshot at theta_c - 3 exactly is inside despite rounding (tilt.cpp)
DEGREES = 180.0 / np.pi


def window(f):
    """The averaging window [low, high] and whether base contacts count, as analysed."""
    if "texture" in f:  # the analysis's own record of what it pooled
        t = f["texture"].attrs
        return float(t["window_low"]), float(t["window_high"]), bool(t["includes_base_contacts"])
    # A file of another code in SPEC section 5's layout: [theta_c - window, theta_c], and
    # base contacts count (SPEC section 2's default).
    theta_c = float(f.attrs["theta_c"])
    return theta_c - float(f.attrs.get("window", 3.0)), theta_c, True


def surface_columns(x, x0, span, columns, wraps):
    """The column of each abscissa x (texture.cpp Surface::column): equal columns from x0."""
    if columns <= 1 or not span > 0:
        return np.zeros(len(x), dtype=np.int64)
    u = x - x0
    if wraps:  # periodic bed: fold x into [0, W)
        u = u - span * np.floor(u / span)
    index = np.floor(u / span * columns)
    index = np.where(index >= 0, index, 0)  # also NaN
    return np.minimum(columns - 1, index).astype(np.int64)


def depth_normalised_forces(pos, radius, fixed, width, point, f_n, kept):
    """F / F_h of every contact of one snapshot (texture.cpp normalised_forces)."""
    if width > 0:  # periodic: columns over [0, W)
        x0, span, wraps = 0.0, width, True
    else:  # not periodic: over the grains' extent
        x0 = np.min(pos[:, 0] - radius)
        span, wraps = max(0.0, np.max(pos[:, 0] + radius) - x0), False
    ratio = span / SURFACE_COLUMN_WIDTH
    columns = int(min(np.floor(ratio), 1e6)) if ratio >= 1 else 1
    # The local free surface: the highest top of the free grains in each column (the fixed
    # ones only if there is no free grain); an empty column takes the mean of the others.
    top = ~fixed if np.any(~fixed) else np.ones_like(fixed)
    height = np.full(columns, -np.inf)
    cols = surface_columns(pos[top, 0], x0, span, columns, wraps)
    np.maximum.at(height, cols, pos[top, 1] + radius[top])
    filled = np.isfinite(height)
    height[~filled] = height[filled].mean() if filled.any() else 0.0
    # Depth of a contact point below the surface of its column, clamped at 0 (no contact is
    # left out for its depth), in layers 1 D thick. F_h: the mean f_N of the layer's kept
    # contacts (of all of them when the layer has only dropped base contacts).
    depth = np.maximum(0.0, height[surface_columns(point[:, 0], x0, span, columns, wraps)]
                       - point[:, 1])
    layer = np.floor(depth / LAYER_THICKNESS).astype(np.int64)
    kept_force = np.bincount(layer, weights=np.where(kept, f_n, 0.0))
    kept_count = np.bincount(layer, weights=kept.astype(float))
    all_force, all_count = np.bincount(layer, weights=f_n), np.bincount(layer)
    with np.errstate(invalid="ignore", divide="ignore"):  # layers without contacts: unused
        f_h = np.where(kept_count > 0, kept_force / kept_count, all_force / all_count)[layer]
        return np.where(f_h > 0, f_n / f_h, 0.0)


def pooled_contacts(f, low, high, include_base):
    """eta, unit normal, F/F_h and stress sum of the kept contacts of the window's snapshots."""
    eta, normal, normalised, stress, steps = [], [], [], np.zeros((2, 2)), []
    # Pooled in increasing step, as the service does (the names are zero-padded steps). The
    # snapshots of /survey (every 0.5 degree before the window, for the cluster analysis)
    # are not part of the texture.
    for name in sorted(f["snapshots"]):
        g = f["snapshots"][name]
        if not low - WINDOW_MARGIN <= g.attrs["theta"] <= high + WINDOW_MARGIN:
            continue
        steps.append(int(g.attrs["step"]))
        # This program writes width and friction on every snapshot; other codes at the root.
        mu = float(g.attrs.get("friction", f.attrs.get("friction")))
        width = float(g.attrs.get("width", f.attrs.get("width", 0.0)))
        pos, radius = g["grain_position"][()], g["grain_radius"][()]
        fixed = g["grain_fixed"][()].astype(bool)
        a, b = g["contact_grains"][()].astype(np.int64).T
        f_n, f_t = g["contact_force"][()].T
        point = g["contact_point"][()]
        n = g["contact_normal"][()]
        n = n / np.sqrt(n[:, 0] * n[:, 0] + n[:, 1] * n[:, 1])[:, None]
        # Contacts with the fixed base count unless the analysis said otherwise (SPEC 2).
        kept = np.ones(len(a), bool) if include_base else ~(fixed[a] | fixed[b])
        # eta = |f_T| / (mu f_N) clamped to [0, 1]; a contact that can carry no friction
        # (mu f_N = 0) is fully mobilised by any tangential force.
        bound, tangential = mu * f_n, np.abs(f_t)
        with np.errstate(invalid="ignore", divide="ignore"):
            e = np.where(bound > 0, np.clip(tangential / bound, 0.0, 1.0),
                         (tangential > 0).astype(float))
        # F / F_h needs every contact of the snapshot (the surface and the layers' means).
        fnorm = depth_normalised_forces(pos, radius, fixed, width, point, f_n, kept)
        # Stress sum_c f l^T: force on b from a (f_N n + f_T t, t = e_z x n), branch a -> b
        # with the minimum image in x. Its direction does not depend on the area divided by.
        t = np.column_stack([-n[:, 1], n[:, 0]])
        force = f_n[:, None] * n + f_t[:, None] * t
        branch = pos[b] - pos[a]
        if width > 0:
            branch[:, 0] -= width * np.round(branch[:, 0] / width)
        stress += force[kept].T @ branch[kept]
        eta.append(e[kept])
        normal.append(n[kept])
        normalised.append(fnorm[kept])
    if not steps:
        raise ValueError(f"no snapshot in the window [{low}, {high}]")
    return np.concatenate(eta), np.concatenate(normal), np.concatenate(normalised), stress, steps


def principal(a, b, d):
    """lambda1, lambda2, anisotropy, direction of [[a, b], [b, d]] (principal_values)."""
    mean, radius = 0.5 * (a + d), np.hypot(0.5 * (a - d), b)
    lambda1, lambda2 = mean + radius, mean - radius
    trace = lambda1 + lambda2
    # a = 2 (lambda1 - lambda2) for a fabric (trace 1): the a of an orientation density
    # (1/pi)(1 + a cos 2(phi - theta)), in which the paper's 0.75 comes out (SPEC 3).
    anisotropy = 2.0 * (lambda1 - lambda2) / np.where(trace > 0, trace, 1.0)
    direction = 0.5 * np.arctan2(2.0 * b, a - d) * DEGREES  # of the major axis, from +x
    direction = np.where(direction <= -90.0, direction + 180.0, direction)  # (-90, 90]
    scale = np.maximum(np.maximum(np.abs(a), np.abs(d)), np.abs(b))
    direction = np.where(radius <= 1e-12 * scale, 0.0, direction)  # isotropic: 0
    return lambda1, lambda2, anisotropy, direction


def recompute(path):
    """The texture numbers of Figs. 2, 4 and 5a from the raw snapshots of a run file."""
    with h5py.File(path, "r") as f:
        low, high, include_base = window(f)
        eta, n, fnorm, stress, steps = pooled_contacts(f, low, high, include_base)
    xi = np.arange(XI_COUNT) / (XI_COUNT - 1)
    # C_xi are nested: sort by decreasing eta (stably, like std::stable_sort) and count the
    # contacts with eta >= 1 - xi - tolerance; each subset is a prefix of that order, so its
    # sums are cumulative sums read at its size, added in the service's order (hence the
    # same bits).
    order = np.argsort(-eta, kind="stable")
    count = np.searchsorted(-eta[order], -(1.0 - xi - THRESHOLD_TOLERANCE), side="right")
    n = n[order]
    terms = np.column_stack([n[:, 0] * n[:, 0], n[:, 0] * n[:, 1], n[:, 1] * n[:, 1],
                             fnorm[order]])
    sums = np.vstack([np.zeros(4), np.cumsum(terms, axis=0)])[count]
    with np.errstate(invalid="ignore", divide="ignore"):  # empty subsets: undefined (NaN)
        mean = sums / np.where(count > 0, count, np.nan)[:, None]
    lambda1, lambda2, anisotropy, direction = principal(mean[:, 0], mean[:, 1], mean[:, 2])
    stress_direction = principal(stress[0, 0], 0.5 * (stress[0, 1] + stress[1, 0]),
                                 stress[1, 1])[3]
    return {
        "window": [low, high], "snapshots": len(steps), "contacts": len(eta),
        "includes_base_contacts": include_base, "xi": xi, "p_xi": count / max(len(eta), 1),
        "fabric/lambda1": lambda1, "fabric/lambda2": lambda2,
        "fabric/anisotropy": anisotropy, "fabric/direction": direction,
        "mean_force": mean[:, 3], "stress_direction": float(stress_direction),
    }


ARRAYS = ["xi", "p_xi", "fabric/lambda1", "fabric/lambda2", "fabric/anisotropy",
          "fabric/direction", "mean_force"]


def served(path, texture_json):
    """The served numbers: from the texture JSON (null: undefined) or the file's /texture."""
    if texture_json:
        with open(texture_json) as stream:
            doc = json.load(stream)

        def get(key):
            value = doc
            for part in key.split("/"):
                value = value[part]
            return value

        out = {key: np.array(get(key), dtype=float) for key in ARRAYS}  # null -> NaN
        for key in ["window", "snapshots", "contacts"]:
            out[key] = doc[key]
        # Not among SPEC section 4's names; when absent, base contacts count (SPEC 2).
        out["includes_base_contacts"] = doc.get("includes_base_contacts", True)
        out["stress_direction"] = np.nan if doc["stress_direction"] is None else doc[
            "stress_direction"]
        return out
    with h5py.File(path, "r") as f:  # the same numbers as datasets; undefined is NaN
        t = f["texture"]
        out = {key: t[key][()] for key in ARRAYS}
        out["window"] = [t.attrs["window_low"], t.attrs["window_high"]]
        out["snapshots"], out["contacts"] = int(t.attrs["snapshots"]), int(t.attrs["contacts"])
        out["includes_base_contacts"] = bool(t.attrs["includes_base_contacts"])
        out["stress_direction"] = float(t.attrs["stress_direction"])
        return out


def difference(mine, theirs, axial=False):
    """The largest |mine - theirs|; undefined in both is equal, in one only is infinite."""
    mine, theirs = np.atleast_1d(np.asarray(mine, float)), np.atleast_1d(np.asarray(theirs, float))
    if mine.shape != theirs.shape:
        return np.inf
    d = np.abs(mine - theirs)
    if axial:  # directions are axial: -89.99 and 90 are 0.01 degree apart
        d = np.minimum(d, 180.0 - d)
    d = np.where(np.isnan(mine) & np.isnan(theirs), 0.0, d)
    return float(np.max(np.where(np.isnan(mine) != np.isnan(theirs), np.inf, d), initial=0.0))


def draw(mine, ref, out, title):
    """Fig. 2 (p_xi), Fig. 4a (a_xi) and 4b (theta_Phi^xi): lines recomputed, dots served."""
    xi = mine["xi"]
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8), constrained_layout=True)
    panels = [("p_xi", r"$p_\xi$", "Fig. 2"), ("fabric/anisotropy", r"$a_\xi$", "Fig. 4a"),
              ("fabric/direction", r"$\theta_\Phi^\xi$ (deg)", "Fig. 4b")]
    for ax, (key, label, name) in zip(axes, panels):
        ax.plot(xi, mine[key], "-", color="C0", label="from /snapshots")
        ax.plot(xi[::5], ref[key][::5], "o", ms=4, mfc="none", color="C1", label="served")
        ax.set(xlabel=r"$\xi$", ylabel=label, title=name, xlim=(0, 1))
        ax.grid(alpha=0.3)
    axes[0].plot([0, 1], [0, 1], "--", color="grey", lw=1, label=r"uniform $\eta$")
    axes[0].set_ylim(0, 1)
    axes[1].set_ylim(bottom=0)
    axes[2].axhline(mine["stress_direction"], ls="--", color="grey", lw=1,
                    label="major stress direction")
    axes[2].set_ylim(-90, 90)
    for ax in axes:
        ax.legend(fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.savefig(out, dpi=110)
    plt.close(fig)


def main():
    parser = argparse.ArgumentParser(
        description="Redraw Figs. 2 and 4 of Staron & Radjai (2005) from a run's raw contact "
                    "snapshots and check them against the served texture document.",
        epilog="Exit status: 0 agreed within the tolerance, 1 not, 2 unreadable input.")
    parser.add_argument("run", type=Path, metavar="RUN.h5",
                        help="the run's HDF5 file (GET /runs/{id}/data.h5)")
    parser.add_argument("--texture", type=Path, metavar="JSON",
                        help="the texture document to check (GET /runs/{id}/texture); "
                             "default: the file's own /texture group")
    parser.add_argument("--figure", type=Path, metavar="PNG",
                        help="where to draw the figures (default: RUN-fig2-fig4.png beside it)")
    parser.add_argument("--tolerance", type=float, default=1e-9, metavar="X",
                        help="largest absolute difference accepted, in each quantity's unit "
                             "(degrees for directions); default 1e-9: the service's numbers come "
                             "from the same doubles, only their last bits may differ (order of "
                             "summation, rounding of atan2)")
    args = parser.parse_args()
    try:
        mine = recompute(args.run)
        ref = served(args.run, args.texture)
    except (OSError, KeyError, TypeError, ValueError) as error:  # not a run file / document
        print(f"read_run.py: {type(error).__name__}: {error}", file=sys.stderr)
        return 2

    figure = args.figure or args.run.with_name(args.run.stem + "-fig2-fig4.png")
    with h5py.File(args.run, "r") as f:
        grains, theta_c = f.attrs.get("grains"), float(f.attrs.get("theta_c", np.nan))
    lo, hi = mine["window"]
    draw(mine, ref, figure, f"{args.run.name}: {grains} grains, theta_c = {theta_c:.2f} deg, "
                            f"window [{lo:.2f}, {hi:.2f}], {mine['snapshots']} snapshots, "
                            f"{mine['contacts']} contacts")
    print(f"{mine['snapshots']} snapshots in [{lo:.3f}, {hi:.3f}] deg, {mine['contacts']} "
          f"contacts (base contacts {'in' if mine['includes_base_contacts'] else 'out'}): "
          f"p_xi(0) = {mine['p_xi'][0]:.4f}, a_0 = {mine['fabric/anisotropy'][0]:.4f}, "
          f"theta_Phi^0 = {mine['fabric/direction'][0]:.2f} deg")
    print(f"figure: {figure}")

    # Counts and the window must be equal; numbers within the tolerance.
    exact = {key: mine[key] == ref[key] for key in
             ["snapshots", "contacts", "includes_base_contacts"]}
    exact["window"] = difference(mine["window"], ref["window"]) <= 1e-12
    diffs = {key: difference(mine[key], ref[key], axial=key.endswith("direction"))
             for key in ARRAYS + ["stress_direction"]}
    source = args.texture or f"{args.run}:/texture"
    for key, equal in exact.items():
        if not equal:
            print(f"  {key}: {mine[key]} here, {ref[key]} in {source}")
    for key, d in diffs.items():
        print(f"  max |difference| {key:18s} {d:.3g}")
    worst = max(diffs, key=diffs.get)
    ok = all(exact.values()) and diffs[worst] <= args.tolerance
    print(f"{'OK' if ok else 'MISMATCH'}: largest difference {diffs[worst]:.3g} ({worst}) "
          f"against {source}, tolerance {args.tolerance:g}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
