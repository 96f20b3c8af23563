#!/usr/bin/env python3
"""Tilt a granular bed in LMGC90 and write the run in our HDF5 layout.

The bed (our JSON bed document) becomes LMGC90 rigid disks (RBDY2/DISKx), periodic in x with
the bed's width, the fixed grains blocked; contacts follow IQS_CLB (no restitution, Coulomb
friction), the time stepping is Moreau-Jean's theta-method (theta = 0.5) and the contact
problem is solved by LMGC90's NLGS. Gravity turns by --tilt-rate degrees every step, from 0:
at step k, theta = k * tilt_rate and g = (sin theta, -cos theta).

The output holds one series point per step and a snapshot every --snapshot-every degrees
(see README.md for the layout). It is written as the run goes, flushed regularly, and closed
properly on SIGTERM or SIGINT, so that a stopped run still leaves a readable file; the root
attribute "complete" tells a finished run (1) from an interrupted one (0).
"""

import argparse
import math
import signal
import sys
import tempfile
import time

import h5py
import numpy as np

from lmgc90_bed import ALERT, ENGINE, SOLVER, THETA_METHOD, Bed, Lmgc90Bed

SERIES = {  # name: dtype
    "step": np.int64,
    "theta": np.float64,
    "kinetic_energy": np.float64,
    "mean_eta": np.float64,
    "contacts": np.int32,
    "iterations": np.int32,
    "residual": np.float64,
    "converged": np.uint8,
}
FLUSH_EVERY = 200  # steps between writes of the series to the file


def parse_args():
    p = argparse.ArgumentParser(description=__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("bed", help="bed document (JSON)")
    p.add_argument("out", help="HDF5 file to write")
    p.add_argument("--time-step", type=float, default=0.0031)
    p.add_argument("--tolerance", type=float, default=1e-4)
    p.add_argument("--check-every", type=int, default=50, help="NLGS sweeps between checks")
    p.add_argument("--norm", default="Quad", choices=["Quad", "QuaN", "Maxm", "QM/16"])
    p.add_argument("--max-iterations", type=int, default=2000, help="NLGS sweeps per step")
    p.add_argument("--tilt-rate", type=float, default=1e-3, help="degrees per step")
    p.add_argument("--friction", type=float, default=0.5)
    p.add_argument("--theta-max", type=float, default=25.0, help="degrees")
    p.add_argument("--snapshot-every", type=float, default=0.1, help="degrees")
    p.add_argument("--stop-energy", type=float, default=1e-2,
                   help="kinetic energy per free grain (m g D) that means a running avalanche")
    p.add_argument("--stop-after", type=float, default=0.5,
                   help="stop once the energy has stayed above --stop-energy this many degrees")
    p.add_argument("--work-dir", help="LMGC90's working directory (default: a new temporary one)")
    args = p.parse_args()
    if args.check_every < 1 or args.max_iterations < 1:
        p.error("--check-every and --max-iterations must be positive")
    if args.tilt_rate <= 0.0 or args.time_step <= 0.0:
        p.error("--tilt-rate and --time-step must be positive")
    return args


class RunFile:
    """The HDF5 output, appended to step by step."""

    def __init__(self, path, args, bed):
        self.file = h5py.File(path, "w")
        attrs = self.file.attrs
        attrs["engine"] = ENGINE
        attrs["width"] = bed.width
        attrs["friction"] = args.friction
        attrs["time_step"] = args.time_step
        attrs["tilt_rate"] = args.tilt_rate
        attrs["tolerance"] = args.tolerance
        attrs["check_every"] = args.check_every
        attrs["norm"] = args.norm
        attrs["max_iterations"] = args.max_iterations
        attrs["theta_max"] = args.theta_max
        attrs["stop_energy"] = args.stop_energy
        attrs["stop_after"] = args.stop_after
        attrs["theta_method"] = THETA_METHOD
        attrs["solver"] = SOLVER
        attrs["alert_distance"] = ALERT
        attrs["grains"] = len(bed.radius)
        attrs["free_grains"] = int(np.count_nonzero(bed.fixed == 0))
        attrs["complete"] = 0
        attrs["stop_reason"] = "running"
        series = self.file.create_group("series")
        self.series = {name: series.create_dataset(name, shape=(0,), maxshape=(None,),
                                                   dtype=dtype, chunks=(4096,))
                       for name, dtype in SERIES.items()}
        self.pending = {name: [] for name in SERIES}
        self.snapshots = self.file.create_group("snapshots")
        self.radius = bed.radius
        self.fixed = bed.fixed

    def add_point(self, **values):
        for name, value in values.items():
            self.pending[name].append(value)
        if len(self.pending["step"]) >= FLUSH_EVERY:
            self.flush()

    def flush(self):
        count = len(self.pending["step"])
        if count:
            for name, data in self.series.items():
                start = data.shape[0]
                data.resize((start + count,))
                data[start:] = np.asarray(self.pending[name], dtype=SERIES[name])
                self.pending[name].clear()
        self.file.flush()

    def add_snapshot(self, step, theta, positions, contacts):
        grains, normal, force, point = contacts
        g = self.snapshots.create_group("%06d" % step)
        g.attrs["theta"] = float(theta)
        g.attrs["step"] = np.int64(step)
        g.create_dataset("grain_position", data=positions, dtype=np.float64)
        g.create_dataset("grain_radius", data=self.radius, dtype=np.float64)
        g.create_dataset("grain_fixed", data=self.fixed, dtype=np.uint8)
        g.create_dataset("contact_grains", data=grains.reshape(-1, 2), dtype=np.int32)
        g.create_dataset("contact_normal", data=normal.reshape(-1, 2), dtype=np.float64)
        g.create_dataset("contact_force", data=force.reshape(-1, 2), dtype=np.float64)
        g.create_dataset("contact_point", data=point.reshape(-1, 2), dtype=np.float64)

    def close(self, complete, reason):
        self.flush()
        self.file.attrs["complete"] = int(complete)
        self.file.attrs["stop_reason"] = reason
        self.file.close()


def mean_mobilisation(force, friction):
    # Clipped at 1 like our engine's: NLGS leaves |f_T| a tolerance above mu f_N at most.
    if len(force) == 0 or friction <= 0.0:
        return 0.0
    return float(np.mean(np.minimum(1.0, np.abs(force[:, 1]) / (friction * force[:, 0]))))


def main():
    args = parse_args()
    bed = Bed.load(args.bed)
    work_dir = args.work_dir or tempfile.mkdtemp(prefix="lmgc90-tilt-")
    out = RunFile(args.out, args, bed)
    # A signal only asks the loop to stop after its step: the file is never left mid-write.
    signals = []
    for signum in (signal.SIGTERM, signal.SIGINT):
        signal.signal(signum, lambda number, _frame: signals.append(signal.Signals(number).name))
    reason = "error"
    try:
        model = Lmgc90Bed(bed, work_dir, args.friction, args.time_step, args.tolerance,
                          args.check_every, args.norm, args.max_iterations)
        total_steps = math.ceil(args.theta_max / args.tilt_rate - 1e-9)
        snapshot_interval = max(1, round(args.snapshot_every / args.tilt_rate))
        progress_interval = max(1, round(0.5 / args.tilt_rate))
        stop_steps = max(1, math.ceil(args.stop_after / args.tilt_rate - 1e-9))
        steps_above = 0
        sweeps_since = 0
        started = time.monotonic()
        print("%s: %d grains (%d free), width %g, %d steps to %g degrees, work dir %s" % (
            ENGINE, len(bed.radius), out.file.attrs["free_grains"], bed.width, total_steps,
            args.theta_max, work_dir), file=sys.stderr, flush=True)
        reason = "theta_max"
        for step in range(1, total_steps + 1):
            theta = min(args.theta_max, step * args.tilt_rate)
            t = math.radians(theta)
            iterations, residual, converged = model.step((math.sin(t), -math.cos(t)))
            energy = model.kinetic_energy()
            contacts = model.contacts()
            force = contacts[2]
            out.add_point(step=step, theta=theta, kinetic_energy=energy,
                          mean_eta=mean_mobilisation(force, args.friction),
                          contacts=len(force), iterations=iterations, residual=residual,
                          converged=converged)
            if step % snapshot_interval == 0:
                out.add_snapshot(step, theta, model.positions(), contacts)
            sweeps_since += iterations
            if step % progress_interval == 0:
                print("theta %7.3f  energy %.3e  sweeps %4d (mean %.0f)  contacts %d  %.0f s" % (
                    theta, energy, iterations, sweeps_since / progress_interval, len(force),
                    time.monotonic() - started), file=sys.stderr, flush=True)
                sweeps_since = 0
            steps_above = steps_above + 1 if energy > args.stop_energy else 0
            if steps_above >= stop_steps:
                reason = "avalanche"
                print("theta %7.3f: energy above %g for %g degrees, stopping" % (
                    theta, args.stop_energy, args.stop_after), file=sys.stderr, flush=True)
                break
            if signals:
                reason = "interrupted by " + signals[0]
                print("theta %7.3f: %s" % (theta, reason), file=sys.stderr, flush=True)
                break
    except Exception as e:
        reason = "error: %s" % e
        raise
    finally:
        complete = reason in ("theta_max", "avalanche")
        out.close(complete, reason)
    return 0 if complete else 1


if __name__ == "__main__":
    sys.exit(main())
