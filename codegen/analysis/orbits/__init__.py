"""Periodic orbits of DDEs: collocation (C core), Floquet multipliers, branches, folds, danger zones
(and their check by simulation, ``verify``).

May import the simulation room (integrate, equilibrium), the stability
analysis (Hopf points, MMS) and the extension loader; nothing above.
"""

from .branch import BranchPoint, OrbitBranch, SpecialPoint, from_simulation, orbit_at, orbit_branch
from .collocation import Orbit, OrbitSolveError
from .danger import DangerChart, danger_zone
from .fold_curves import FoldCurve, FoldPoint, fold_curve, fold_curves
from .verify import DangerVerification, verify_danger

__all__ = ["BranchPoint", "DangerChart", "FoldCurve", "Orbit", "OrbitBranch", "OrbitSolveError",
           "SpecialPoint", "danger_zone", "fold_curve", "from_simulation", "orbit_at", "orbit_branch"]
__all__ += ["DangerVerification", "verify_danger"]
__all__ += ["FoldPoint", "fold_curves"]
