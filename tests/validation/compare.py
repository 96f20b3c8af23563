#!/usr/bin/env python3
"""Side-by-side table of tilt runs: this program's run files and another code's (LMGC90's,
written by tests/validation/lmgc90/tilt.py), each analysed by `granular analyse` so that one
onset criterion and one texture analysis serve both.

    compare.py LABEL=RUN.h5:TEXTURE.json [LABEL=RUN.h5:TEXTURE.json ...]

RUN.h5 gives the series (kinetic energy against theta, sweeps); TEXTURE.json is the document
that `granular analyse RUN.h5 --texture TEXTURE.json` wrote. Prints two Markdown tables: the
texture side by side, then the median kinetic energy per grain in each degree of the tilt.
"""

import json
import sys

import h5py
import numpy as np

XI = (0.0, 0.05, 0.1, 0.3, 0.5, 0.7, 0.9)


def first_theta_above(theta, energy, level):
    above = np.nonzero(energy > level)[0]
    return float(theta[above[0]]) if above.size else float("nan")


def median_in(theta, values, low, high):
    inside = (theta >= low) & (theta < high)
    return float(np.median(values[inside])) if inside.any() else float("nan")


def energy_by_degree(run_file):
    with h5py.File(run_file, "r") as f:
        theta = f["series/theta"][:]
        energy = f["series/kinetic_energy"][:]
    return {int(d): median_in(theta, energy, d, d + 1) for d in np.unique(np.floor(theta))}


def row_values(run_file, texture_file):
    with h5py.File(run_file, "r") as f:
        theta = f["series/theta"][:]
        energy = f["series/kinetic_energy"][:]
        sweeps = f["series/iterations"][:]
    t = json.load(open(texture_file))
    fabric = t["fabric"]
    polar = t["eta_polar"]
    peak = max(range(len(polar["eta"])), key=lambda k: polar["eta"][k] or -1.0)
    groups = t.get("groups", {})
    return {
        "theta_c (onset.hpp)": "%.2f" % t["theta_c"],
        "first E > 1e-3 at": "%.2f" % first_theta_above(theta, energy, 1e-3),
        "first E > 1e-2 at": "%.2f" % first_theta_above(theta, energy, 1e-2),
        "median E, 1-3 deg": "%.1e" % median_in(theta, energy, 1.0, 3.0),
        "median E, 10-12 deg": "%.1e" % median_in(theta, energy, 10.0, 12.0),
        "median sweeps, 1-3 deg": "%d" % median_in(theta, sweeps, 1.0, 3.0),
        "snapshots / contacts": "%d / %d" % (t["snapshots"], t["contacts"]),
        "p_xi at " + " ".join("%g" % x for x in XI):
            " ".join("%.3f" % t["p_xi"][round(100 * x)] for x in XI),
        "mean eta": "%.3f" % t["mean_eta"],
        "a_0": "%.3f" % fabric["anisotropy"][0],
        "a of all contacts": "%.3f" % t["fabric_all"]["anisotropy"],
        "min a_xi (at xi)": "%.3f (%.2f)" % (t["anisotropy_min"]["value"], t["anisotropy_min"]["xi"]),
        "fabric direction xi=0 / xi=1": "%+.1f / %+.1f" % (fabric["direction"][0], fabric["direction"][100]),
        "stress direction": "%+.1f" % t["stress_direction"],
        "peak of eta_phi": "%+.0f" % polar["phi"][peak],
        "C_0.05 weak (F/F_h < 1)": "%.1f %%" % (100 * t["weak_fraction_c005"]),
        "eta < 0.3": "%.1f %%" % (100 * groups["low_mobilisation"]) if "low_mobilisation" in groups else "-",
    }


def main(argv):
    if len(argv) < 2:
        sys.exit(__doc__)
    columns = []
    for arg in argv[1:]:
        label, _, files = arg.partition("=")
        run_file, _, texture_file = files.partition(":")
        columns.append((label, row_values(run_file, texture_file)))
    print("| quantity | " + " | ".join(label for label, _ in columns) + " |")
    print("|---" * (len(columns) + 1) + "|")
    for key in columns[0][1]:
        print("| %s | %s |" % (key, " | ".join(values[key] for _, values in columns)))

    energies = [energy_by_degree(files.partition(":")[0]) for files in
                (arg.partition("=")[2] for arg in argv[1:])]
    degrees = sorted(set().union(*energies))
    print()
    print("| theta (degrees) | " + " | ".join(label for label, _ in columns) + " |")
    print("|---" * (len(columns) + 1) + "|")
    for d in degrees:
        cells = ("%.1e" % e[d] if d in e else "-" for e in energies)
        print("| %d-%d | %s |" % (d, d + 1, " | ".join(cells)))


if __name__ == "__main__":
    main(sys.argv)
