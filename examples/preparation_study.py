#!/usr/bin/env python3
"""The preparation study of docs/preparation.md: beds made by each protocol, tilted, and scored
against the paper's numbers.

    examples/preparation_study.py run POINTS.txt --dir DIR [--seeds 11 12 13] [--jobs 2]
        [--granular build/release/server/granular] [--base '{"grains": 2000, "width": 50}']
    examples/preparation_study.py table POINTS.txt --dir DIR [--seeds ...]

POINTS.txt holds one point a line: a name, then the JSON of the parameters it sets over the
base, e.g. `rain1 {"preparation": "rain", "rain_intensity": 1}`. `run` makes the runs that
are missing in DIR with `granular run` (DIR/NAME_sSEED.{params,res,tex}.json and .h5, one
thread a run, --jobs runs at once); `table` prints, per point, the mean and the standard
deviation over the seeds of the bed's packing and fabric at theta = 0 and of the quantities of
the window, as Markdown tables, with a score: how many of the paper's 13 numbers the point
reproduces within the seeds' scatter (SCORING below), and how many of them its mean comes
closer to than the first point's (the reference: a noisy point scores by its scatter, this
count does not).
"""

import argparse
import json
import math
import os
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor

# The paper's 13 numbers (Staron & Radjai 2005; docs/reproduction.md) and when a point
# reproduces each: the paper's value within two standard deviations of the seeds' mean, the
# deviation floored at `floor` (the resolution of the quantity, or the paper's "about").
SCORING = [
    # key, label, paper's value, floor of the deviation
    ("solid_fraction", "solid fraction", 0.82, 0.002),
    ("theta_c", "theta_c", 20.0, 0.5),  # "about 20": within a degree
    ("p0", "p_xi(0)", 0.18, 0.005),
    ("a0", "a_0", 0.75, 0.01),
    ("a_all", "a of all", 0.25, 0.01),
    ("a_min", "min a_xi", 0.0, 0.025),  # "close to zero": within 0.05 of it
    ("xi_min", "xi of min", 0.7, 0.025),
    ("dir0", "direction at xi = 0", 40.0, 1.0),
    ("rotation", "rotation", 90.0, 1.0),
    ("stress", "stress direction", -50.0, 1.0),
    ("peak", "peak of eta_phi", 25.0, 5.0),  # 10-degree sectors
    ("weak005", "C_0.05 weak", 0.90, 0.005),
    ("low_eta", "eta < 0.3", 0.40, 0.005),
]

BED_KEYS = [
    ("solid_fraction", "solid fraction"),
    ("height", "height (D)"),
    ("coordination", "z"),
    ("rattlers", "rattlers"),
    ("bed_a_all", "a, all"),
    ("bed_dir_all", "direction, all"),
    ("bed_a_strong", "a, strong"),
    ("bed_dir_strong", "direction, strong"),
]


def parse_points(path):
    points = []
    with open(path) as f:
        for line in f:
            line = line.strip()
            if not line or line.startswith("#"):
                continue
            name, params = line.split(None, 1)
            points.append((name, json.loads(params)))
    return points


def run_one(granular, directory, base, name, params, seed):
    stem = os.path.join(directory, f"{name}_s{seed}")
    if os.path.exists(stem + ".res.json"):
        return stem, "kept"
    body = dict(base)
    body.update(params)
    body["seed"] = seed
    with open(stem + ".params.json", "w") as f:
        json.dump(body, f)
    with open(stem + ".log", "w") as log:
        done = subprocess.run([granular, "run", stem + ".params.json", "--out", stem + ".h5",
                               "--texture", stem + ".tex.json", "--result", stem + ".res.tmp",
                               "--no-bed-cache", "--threads", "1"], stderr=log)
    if done.returncode != 0:
        return stem, f"failed ({done.returncode}, see {stem}.log)"
    os.replace(stem + ".res.tmp", stem + ".res.json")
    return stem, "made"


def quantities(stem):
    """The numbers of one run, from its result and texture documents."""
    with open(stem + ".res.json") as f:
        result = json.load(f)
    with open(stem + ".tex.json") as f:
        texture = json.load(f)
    bed = result["bed"]
    fabric = bed.get("fabric") or {}
    values = {
        "solid_fraction": bed["solid_fraction"],
        "height": bed["height"],
        "coordination": fabric.get("coordination"),
        "rattlers": fabric.get("rattler_fraction"),
        "bed_a_all": (fabric.get("fabric_all") or {}).get("anisotropy"),
        "bed_dir_all": (fabric.get("fabric_all") or {}).get("direction"),
        "bed_a_strong": (fabric.get("fabric_strong") or {}).get("anisotropy"),
        "bed_dir_strong": (fabric.get("fabric_strong") or {}).get("direction"),
        "theta_c": texture["theta_c"],
    }
    values["p0"] = texture["p_xi"][0]
    values["a0"] = texture["fabric"]["anisotropy"][0]
    values["a_all"] = texture["fabric_all"]["anisotropy"]
    values["a_min"] = texture["anisotropy_min"]["value"]
    values["xi_min"] = texture["anisotropy_min"]["xi"]
    directions = texture["fabric"]["direction"]
    values["dir0"] = directions[0]
    # The rotation from xi = 0 to xi = 1, axial: the smaller turn, in [0, 90] (none where a
    # subset is empty, as C_0 of a small bed may be).
    values["rotation"] = None
    if directions[0] is not None and directions[-1] is not None:
        turn = abs(directions[-1] - directions[0]) % 180.0
        values["rotation"] = min(turn, 180.0 - turn)
    values["stress"] = texture["stress_direction"]
    polar = texture["eta_polar"]
    sectors = [(e, phi) for e, phi in zip(polar["eta"], polar["phi"]) if e is not None]
    values["peak"] = max(sectors)[1] if sectors else None
    values["weak005"] = texture["weak_fraction_c005"]
    values["low_eta"] = texture["groups"]["low_mobilisation"]
    values["wall"] = result["wall_seconds"]
    return values


# Directions of axes, in (-90, 90]: averaged as axes (+89 and -89 are 2 degrees apart).
AXIAL_KEYS = {"bed_dir_all", "bed_dir_strong", "dir0", "stress", "peak"}


def mean_sd(samples, axial=False):
    samples = [s for s in samples if s is not None]
    if not samples:
        return None, None
    if axial:
        # The mean axis from the doubled angles, then each sample as its nearest turn of it.
        centre = 0.5 * math.degrees(math.atan2(
            sum(math.sin(math.radians(2 * s)) for s in samples),
            sum(math.cos(math.radians(2 * s)) for s in samples)))
        samples = [centre + ((s - centre + 90.0) % 180.0 - 90.0) for s in samples]
    mean = sum(samples) / len(samples)
    if axial and mean <= -90.0:
        mean += 180.0
    elif axial and mean > 90.0:
        mean -= 180.0
    if len(samples) < 2:
        return mean, 0.0
    centred = sum(samples) / len(samples)
    return mean, math.sqrt(sum((s - centred) ** 2 for s in samples) / (len(samples) - 1))


def cell(mean, sd, digits):
    if mean is None:
        return "—"
    return f"{mean:.{digits}f} ± {sd:.{digits}f}"


def digits_of(key):
    if key in ("theta_c", "dir0", "rotation", "stress", "peak", "bed_dir_all", "bed_dir_strong",
               "height"):
        return 1
    if key in ("coordination", "solid_fraction", "p0", "a0", "a_all", "a_min", "xi_min",
               "weak005", "low_eta", "bed_a_all", "bed_a_strong", "rattlers"):
        return 3
    return 2


def table(points, directory, seeds):
    rows = []
    for name, params in points:
        runs = [quantities(os.path.join(directory, f"{name}_s{seed}")) for seed in seeds
                if os.path.exists(os.path.join(directory, f"{name}_s{seed}.res.json"))]
        if not runs:
            continue
        stats = {key: mean_sd([r[key] for r in runs], key in AXIAL_KEYS) for key in runs[0]}
        score = []
        for key, _, paper, floor in SCORING:
            mean, sd = stats[key]
            score.append(mean is not None and abs(mean - paper) <= 2.0 * max(sd, floor))
        rows.append((name, params, len(runs), stats, score))

    print("| point | parameters | seeds | " + " | ".join(label for _, label in BED_KEYS) + " |")
    print("|---" * (3 + len(BED_KEYS)) + "|")
    for name, params, n, stats, _ in rows:
        print(f"| {name} | `{json.dumps(params)}` | {n} | " +
              " | ".join(cell(*stats[key], digits_of(key)) for key, _ in BED_KEYS) + " |")
    print()
    print("| point | " + " | ".join(f"{label} ({paper:g})" for _, label, paper, _ in SCORING) +
          f" | score | closer than {rows[0][0]} | wall (s) |")
    print("|---" * (4 + len(SCORING)) + "|")
    reference = rows[0][3]
    for name, _, _, stats, score in rows:
        closer = sum(1 for key, _, paper, _ in SCORING
                     if stats[key][0] is not None and reference[key][0] is not None and
                     abs(stats[key][0] - paper) < abs(reference[key][0] - paper))
        cells = []
        for (key, _, _, _), hit in zip(SCORING, score):
            text = cell(*stats[key], digits_of(key))
            cells.append(f"**{text}**" if hit else text)
        wall = stats["wall"][0]
        print(f"| {name} | " + " | ".join(cells) + f" | {sum(score)} / {len(score)} | "
              f"{closer} / {len(score)} | {wall:.0f} |")


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("command", choices=["run", "table"])
    parser.add_argument("points")
    parser.add_argument("--dir", required=True)
    parser.add_argument("--seeds", type=int, nargs="+", default=[11, 12, 13])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--granular", default="build/release/server/granular")
    parser.add_argument("--base", default='{"grains": 2000, "width": 50}')
    args = parser.parse_args()
    points = parse_points(args.points)
    if args.command == "table":
        table(points, args.dir, args.seeds)
        return 0
    os.makedirs(args.dir, exist_ok=True)
    base = json.loads(args.base)
    jobs = [(name, params, seed) for seed in args.seeds for name, params in points]
    failed = 0
    with ThreadPoolExecutor(max_workers=args.jobs) as pool:
        for stem, outcome in pool.map(lambda job: run_one(args.granular, args.dir, base, *job),
                                      jobs):
            print(f"{stem}: {outcome}", flush=True)
            failed += outcome.startswith("failed")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
