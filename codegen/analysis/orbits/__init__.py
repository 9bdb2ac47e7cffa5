"""Periodic orbits of DDEs: collocation (C core), Floquet multipliers, branches, folds, danger zones.

May import the simulation room (integrate, equilibrium), the stability
analysis (Hopf points, MMS) and the extension loader; nothing above.
"""

from .branch import BranchPoint, OrbitBranch, SpecialPoint, from_simulation, orbit_at, orbit_branch
from .collocation import Orbit, OrbitSolveError

__all__ = ["BranchPoint", "Orbit", "OrbitBranch", "OrbitSolveError", "SpecialPoint", "from_simulation",
           "orbit_at", "orbit_branch"]
