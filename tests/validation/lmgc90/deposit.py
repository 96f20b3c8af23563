#!/usr/bin/env python3
"""Prepare a granular bed with LMGC90's own tools and write it as our bed document.

1. Diameters uniform in [d_min, size_ratio d_min] with mean 1 (d_min = 2 / (1 + size_ratio):
   [0.8, 1.2] for the default 1.5), drawn by pylmgc90.pre.granulo_Random with the seed.
2. A base of fixed grains along y = 0: by default ("rough") grains of the same size
   distribution, side by side and spread evenly over the period like our engine's base;
   "regular" puts touching disks of diameter width / round(width) instead.
3. pylmgc90.pre.depositInBox2D places the free grains one by one, each at its lowest stable
   place, on the flat floor of a box of the bed's width (its deposit on given grains lets
   grains through the gaps of a base, so the base is not given to it). The deposit is lifted
   just clear of the base: the bottoms of its lowest grains at the base's highest top.
4. The bed is then settled dynamically in LMGC90, periodic in x, under g = (0, -1) with the
   tilt runs' contact law and solver (friction --friction, h --time-step): the deposit
   falls onto the base and comes to rest, and the run goes on until the mean
   kinetic energy per free grain has stayed below --rest-energy for --rest-time (or until
   --max-time, then it says so and fails).
5. The final positions go to OUT_BED.json (base grains first; exactly the bed document's
   keys, which POST /beds and granular check strictly), the preparation's parameters to
   OUT_BED.provenance.json beside it.
"""

import argparse
import json
import math
import os
import sys
import tempfile
import time

import numpy as np

from lmgc90_bed import ENGINE, Bed, Lmgc90Bed
from pylmgc90 import pre  # after lmgc90_bed, which keeps our command line from it


def parse_args():
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("out", help="bed document to write (JSON)")
    p.add_argument("--grains", type=int, default=2000, help="free grains")
    p.add_argument("--width", type=float, default=50.0)
    p.add_argument("--seed", type=int, required=True)
    p.add_argument("--size-ratio", type=float, default=1.5, help="largest / smallest diameter")
    p.add_argument("--base", choices=["rough", "regular"], default="rough")
    p.add_argument("--friction", type=float, default=0.5)
    p.add_argument("--time-step", type=float, default=0.0031)
    p.add_argument("--tolerance", type=float, default=1e-4)
    p.add_argument("--check-every", type=int, default=50)
    p.add_argument("--max-iterations", type=int, default=2000)
    p.add_argument("--rest-energy", type=float, default=1e-8, help="m g D per free grain")
    p.add_argument("--rest-time", type=float, default=1.0, help="sqrt(D/g)")
    p.add_argument("--max-time", type=float, default=500.0, help="sqrt(D/g) of settling at most")
    p.add_argument("--work-dir", help="LMGC90's working directory (default: a new temporary one)")
    args = p.parse_args()
    if args.grains < 1 or args.width <= 0.0 or args.size_ratio < 1.0:
        p.error("need --grains >= 1, --width > 0 and --size-ratio >= 1")
    return args


def rough_base(width, r_min, r_max, rng):
    """Fixed grains of the free grains' distribution side by side along y = 0."""
    radii = []
    while True:
        r = rng.uniform(r_min, r_max)
        if 2.0 * (sum(radii) + r) > width:
            break
        radii.append(r)
    radii = np.array(radii)
    gap = (width - 2.0 * radii.sum()) / len(radii)
    x = np.cumsum(2.0 * radii + gap) - radii - gap  # left edges at 0, d0 + gap, ...
    return radii, np.stack([x, np.zeros_like(x)], axis=1)


def regular_base(width):
    n = max(1, round(width))
    d = width / n
    x = (np.arange(n) + 0.5) * d
    return np.full(n, 0.5 * d), np.stack([x, np.zeros_like(x)], axis=1)


def main():
    args = parse_args()
    out = os.path.abspath(args.out)  # before LMGC90 moves into its working directory
    d_min = 2.0 / (1.0 + args.size_ratio)
    r_min, r_max = 0.5 * d_min, 0.5 * args.size_ratio * d_min
    radii = np.asarray(pre.granulo_Random(args.grains, r_min, r_max, args.seed))
    if args.base == "rough":
        rng = np.random.RandomState([args.seed, 1])  # a stream apart from the free grains'
        base_r, base_xy = rough_base(args.width, r_min, r_max, rng)
    else:
        base_r, base_xy = regular_base(args.width)

    height = 4.0 * args.grains / args.width + 10.0  # several times the bed's thickness
    count, coor, deposited = pre.depositInBox2D(radii, args.width, height)
    if count != args.grains:
        sys.exit("depositInBox2D kept %d of %d grains" % (count, args.grains))
    coor = np.asarray(coor).reshape(-1, 2) + [0.0, (base_xy[:, 1] + base_r).max()]
    coor[:, 0] = np.mod(coor[:, 0], args.width)

    bed = Bed(args.width, np.concatenate([base_xy, coor]), np.concatenate([base_r, deposited]),
              np.concatenate([np.ones(len(base_r)), np.zeros(count)]))
    work_dir = args.work_dir or tempfile.mkdtemp(prefix="lmgc90-deposit-")
    model = Lmgc90Bed(bed, work_dir, args.friction, args.time_step, args.tolerance,
                      args.check_every, "Quad", args.max_iterations)
    print("%s: %d free grains on %d base grains, width %g, settling in %s" % (
        ENGINE, count, len(base_r), args.width, work_dir), file=sys.stderr, flush=True)

    rest_steps = math.ceil(args.rest_time / args.time_step)
    max_steps = math.ceil(args.max_time / args.time_step)
    report_every = max(1, round(5.0 / args.time_step))
    quiet = 0
    started = time.monotonic()
    for step in range(1, max_steps + 1):
        iterations, _, _ = model.step((0.0, -1.0))
        energy = model.kinetic_energy()
        quiet = quiet + 1 if energy < args.rest_energy else 0
        if step % report_every == 0:
            print("t %7.1f  energy %.3e  sweeps %4d  %.0f s" % (
                step * args.time_step, energy, iterations, time.monotonic() - started),
                file=sys.stderr, flush=True)
        if quiet >= rest_steps:
            break
    else:
        sys.exit("not at rest after %g time units: energy %.3e" % (args.max_time, energy))

    settled = Bed(args.width, model.positions(), bed.radius, bed.fixed)
    settled.save(out)
    # How the bed was made, beside it (the bed document itself has no room for it).
    provenance = dict(source=ENGINE + " (deposit.py: depositInBox2D, then settled)",
                      seed=args.seed, size_ratio=args.size_ratio, base=args.base,
                      friction=args.friction, time_step=args.time_step,
                      settle_time=step * args.time_step, final_kinetic_energy=energy)
    with open(os.path.splitext(out)[0] + ".provenance.json", "w") as f:
        json.dump(provenance, f, indent=1)
        f.write("\n")
    print("t %.1f: at rest (energy %.3e), %s written" % (step * args.time_step, energy, args.out),
          file=sys.stderr, flush=True)


if __name__ == "__main__":
    main()
