"""A periodic bed of rigid disks simulated by LMGC90, for tilt.py and deposit.py.

Everything here goes through pylmgc90's public API: pylmgc90.pre writes the DATBOX,
pylmgc90.chipy runs the time stepping. LMGC90 keeps one model per process (its Fortran
modules are global), so a process builds one Lmgc90Bed and no more.

Units are those of the bed document: mean diameter 1, g = 1, 2D density 4/pi (a disk of
diameter 1 has mass 1), time in sqrt(D/g).

LMGC90's conventions, and how they map onto ours:
- a DKDKx contact has a candidate (cd) and an antagonist (an); its normal points from the
  antagonist's centre to the candidate's, its tangent is (n_y, -n_x), and (rln, rlt) is the
  reaction on the candidate from the antagonist in that frame.
- our contact (a, b) has its normal from a to b, the tangent t = e_z x n = (-n_y, n_x), and
  the force on b from a is f_N n + f_T t.
So a = antagonist, b = candidate, n is LMGC90's normal as is, f_N = rln and f_T = -rlt.
The verlet copy of the interactions (inter_handler_2D_getAll, after StockRloc) already holds
rl / h, i.e. forces.
"""

import json
import math
import os
import sys

import numpy as np

# pylmgc90.pre parses the command line when first imported (and answers --help itself):
# let it see none of ours.
_argv, sys.argv = sys.argv, sys.argv[:1]
import pylmgc90  # noqa: E402
from pylmgc90 import chipy, pre  # noqa: E402
sys.argv = _argv

ENGINE = "LMGC90 " + pylmgc90.__release__

# LMGC90 computes a disk's mass as rho PI_g r^2, with a PI_g written as a single-precision
# literal (3.1415927): this density makes the mass exactly 1 for a diameter of 1.
DENSITY = 4.0 / float(np.float32(math.pi))
THETA_METHOD = 0.5
SOLVER = "Stored_Delassus_Loops"  # same iterates as Exchange_Local_Global, faster
# Detection margin (in D): pairs closer than this enter the contact problem. It has to exceed
# what a grain travels in one step (|v| h is below 0.02 even in a running avalanche), and
# beyond that it only changes how many open contacts the solver visits.
ALERT = 0.05
NOTHING_LOADED = 0.111e-11  # what LMGC90 writes as norms when no contact carries load
FREE_COLOR = "GRAIN"
BASE_COLOR = "BASEx"


class Bed:
    """The bed document: grains in a periodic strip of the given width."""

    def __init__(self, width, position, radius, fixed):
        self.width = float(width)
        self.position = np.asarray(position, dtype=float).reshape(-1, 2)
        self.radius = np.asarray(radius, dtype=float)
        self.fixed = np.asarray(fixed, dtype=np.uint8)
        n = len(self.radius)
        if self.position.shape[0] != n or self.fixed.shape[0] != n:
            raise ValueError("grain_position, grain_radius and grain_fixed differ in length")
        if not (np.all(self.position[:, 0] >= 0.0) and np.all(self.position[:, 0] < self.width)):
            raise ValueError("grain x coordinates must lie in [0, width)")

    @classmethod
    def load(cls, path):
        with open(path) as f:
            doc = json.load(f)
        return cls(doc["width"], doc["grain_position"], doc["grain_radius"], doc["grain_fixed"])

    def save(self, path):
        # Exactly the document's four keys: POST /beds and granular refuse unknown keys.
        doc = {
            "width": self.width,
            "grain_position": self.position.tolist(),
            "grain_radius": self.radius.tolist(),
            "grain_fixed": [int(f) for f in self.fixed],
        }
        with open(path, "w") as f:
            json.dump(doc, f)
            f.write("\n")


class Lmgc90Bed:
    """One LMGC90 model of a bed, stepped one time step at a time under a given gravity."""

    def __init__(self, bed, work_dir, friction, time_step, tolerance, check_every, norm,
                 max_iterations):
        self.width = bed.width
        self.radius = bed.radius
        self.fixed = bed.fixed.astype(bool)
        self.free = ~self.fixed
        self.tolerance = tolerance
        self.check_every = check_every
        self.norm = norm.ljust(5)[:5]  # LMGC90 reads exactly five characters
        self.max_iterations = max_iterations

        os.makedirs(work_dir, exist_ok=True)
        os.chdir(work_dir)  # LMGC90 reads DATBOX/ and writes OUTBOX/ in the working directory
        # LMGC90 talks on file descriptor 1 (Fortran and C alike): send it to a log, so that
        # our own stdout/stderr stay readable.
        sys.stdout.flush()
        log = os.open("lmgc90.log", os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
        os.dup2(log, 1)
        os.close(log)

        self._write_datbox(bed, friction)
        chipy.Initialize()
        chipy.checkDirectories()
        chipy.utilities_DisableLogMes()
        chipy.SetDimension(2, 1)
        chipy.TimeEvolution_SetTimeStep(time_step)
        chipy.Integrator_InitTheta(THETA_METHOD)
        chipy.ReadDatbox(deformable=False)
        # BODIES.DAT carries 8 significant digits: give LMGC90 the exact centres back.
        coor = np.zeros((len(self.radius), 3))
        coor[:, :2] = bed.position
        for i, c in enumerate(coor):
            chipy.RBDY2_PutBodyVector("Coor0", i + 1, c)
        chipy.bulk_behav_SetDensity("GRAIN", DENSITY)  # BULK_BEHAV.DAT has 8 digits too
        chipy.SetPeriodicCondition(xperiod=self.width)
        chipy.ComputeMass()
        self.mass = np.asarray(chipy.RBDY2_GetAllMass())
        self.inertia = 0.5 * self.mass * self.radius ** 2
        self._norm_file = "NORM_NLGS.DAT"  # in the working directory

    def _write_datbox(self, bed, friction):
        mats = pre.materials()
        mat = pre.material(name="GRAIN", materialType="RIGID", density=DENSITY)
        mats.addMaterial(mat)
        mods = pre.models()
        mod = pre.model(name="rigid", physics="MECAx", element="Rxx2D", dimension=2)
        mods.addModel(mod)
        bodies = pre.avatars()
        # Bodies are numbered in insertion order: LMGC90 body i + 1 is grain i of the bed.
        for (x, y), r, fixed in zip(bed.position, bed.radius, bed.fixed):
            body = pre.rigidDisk(r=float(r), center=[float(x), float(y)], model=mod,
                                 material=mat, color=BASE_COLOR if fixed else FREE_COLOR)
            if fixed:
                body.imposeDrivenDof(component=[1, 2, 3], dofty="vlocy")
            bodies += body
        tacts = pre.tact_behavs()
        law = pre.tact_behav(name="iqsc0", law="IQS_CLB", fric=friction)
        tacts += law
        sees = pre.see_tables()
        # Free-free and free-base pairs only: two base grains never interact.
        for color in (FREE_COLOR, BASE_COLOR):
            sees += pre.see_table(CorpsCandidat="RBDY2", candidat="DISKx",
                                  colorCandidat=FREE_COLOR, behav=law,
                                  CorpsAntagoniste="RBDY2", antagoniste="DISKx",
                                  colorAntagoniste=color, alert=ALERT)
        pre.writeDatbox(2, mats, mods, bodies, tacts, sees, gravy=[0.0, -1.0, 0.0])

    def step(self, gravity):
        """One time step under gravity (gx, gy). Returns (iterations, residual, converged)."""
        chipy.IncrementStep()
        chipy.bulk_behav_SetGravity(np.array([gravity[0], gravity[1], 0.0]))
        chipy.ComputeFext()
        chipy.ComputeBulk()
        chipy.ComputeFreeVelocity()
        chipy.SelectProxTactors()
        chipy.RecupRloc()
        iterations, residual, converged = self._solve()
        chipy.UpdateTactBehav()
        chipy.StockRloc()
        chipy.ComputeDof()
        chipy.UpdateStep()
        return iterations, residual, converged

    def _solve(self):
        # nlgs_ExSolver's own loop, spelled out so that the sweep count is known.
        chipy.nlgs_NormCheck()  # (re)opens NORM_NLGS.DAT: one line of norms per check
        chipy.nlgs_SetCheckType(self.norm, self.tolerance, 1.0)
        chipy.nlgs_ExPrep(SOLVER)
        iterations = 0
        state = 0
        while iterations < self.max_iterations:
            sweeps = min(self.check_every, self.max_iterations - iterations)
            chipy.nlgs_ExIter(sweeps)
            iterations += sweeps
            state = chipy.nlgs_AfterIterCheck()  # 0 converged, 1 not yet, -1 NaN
            if state != 1:
                break
        if state == -1:
            raise FloatingPointError("LMGC90's NLGS diverged (NaN impulses)")
        chipy.nlgs_ExPost()  # also closes NORM_NLGS.DAT
        return iterations, self._last_residual(), state == 0

    def _last_residual(self):
        """The convergence quantity of the last check, on the scale of the tolerance.

        NORM_NLGS.DAT holds |MeanDVoR|, QuadDVR, QuadDV (Maxm versions for Maxm) divided by
        the tolerance, one line per check; LMGC90 has converged when all three are below 1.
        QM/16 writes nothing there: NaN. No line at all, or LMGC90's placeholder norms when no
        contact carries load, mean nothing to solve: 0.
        """
        if self.norm not in ("Quad ", "QuaN ", "Maxm "):
            return math.nan
        with open(self._norm_file) as f:
            lines = [line for line in f.read().split("\n") if line.strip()]
        if not lines:
            return 0.0
        values = [abs(float(v.replace("D", "E"))) for v in lines[-1].split()[:3]]
        if all(v == NOTHING_LOADED for v in values):
            return 0.0
        return max(values) * self.tolerance

    def positions(self):
        """Centres (N x 2), x wrapped into [0, width)."""
        coor = np.asarray(chipy.RBDY2_GetAllBodyVector("Coor_"))[:, :2].copy()
        coor[:, 0] = np.mod(coor[:, 0], self.width)
        return coor

    def kinetic_energy(self):
        """Mean over the free grains of 0.5 m v^2 + 0.5 I w^2."""
        v = np.asarray(chipy.RBDY2_GetAllBodyVector("V____"))
        e = 0.5 * self.mass * (v[:, 0] ** 2 + v[:, 1] ** 2) + 0.5 * self.inertia * v[:, 2] ** 2
        return float(np.mean(e[self.free])) if self.free.any() else 0.0

    def contacts(self):
        """Contacts with f_N > 0 in our convention: grains (a, b), normal, (f_N, f_T), point."""
        if chipy.inter_handler_2D_getNb(chipy.DKDKx_ID) == 0:
            return (np.zeros((0, 2), np.int32), np.zeros((0, 2)), np.zeros((0, 2)),
                    np.zeros((0, 2)))
        idata = np.asarray(chipy.inter_handler_2D_getAllIdata(chipy.DKDKx_ID))
        rdata = np.asarray(chipy.inter_handler_2D_getAll(chipy.DKDKx_ID))
        # rdata columns: point(2), t(2), n(2), rlt, rln, vlt, vln, gap; idata: cd body,
        # an body are columns 2 and 3 (1-based body numbers).
        loaded = rdata[:, 7] > 0.0
        rdata = rdata[loaded]
        idata = idata[loaded]
        grains = np.stack([idata[:, 3] - 1, idata[:, 2] - 1], axis=1).astype(np.int32)
        normal = rdata[:, 4:6].copy()
        force = np.stack([rdata[:, 7], -rdata[:, 6]], axis=1)
        point = rdata[:, 0:2].copy()
        point[:, 0] = np.mod(point[:, 0], self.width)
        return grains, normal, force, point
