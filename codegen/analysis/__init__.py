"""The analysis room: spectrum, Hopf points and curves, charts and surface, criticality (MMS, normal form).

Files: ``pseudospectral`` (generator discretisation), ``spectrum`` (rightmost
roots, unstable counts, crossing direction), ``charfun`` (the characteristic
function on the imaginary axis, Hopf types), ``hopf`` (points along one
parameter), ``curves`` (continuation and closed forms), ``charts`` (labelled
charts, the stability surface), ``chart_check`` and ``chart_curves`` (the
self-check of a chart: labels by counts, every change of count explained by a
curve, missing curves reseeded), ``raster`` (fine rasters of a chart),
``criticality`` (MMS alpha/beta, Lyapunov coefficient, generalised Hopf points),
``equilibria`` (branches of equilibria and their folds; which equilibrium is analysed),
``orbits/`` (periodic orbits: collocation, Floquet multipliers, branches, folds of
cycles, the danger-zone chart).
May import: ``simulate``, ``build.extension``, ``models``, ``model``; never ``sweep``, ``paper`` or ``cli``.
"""

from .charfun import HopfCurve, HopfPoint
from .charts import StabilityChart, stability_chart, stability_surface
from .criticality import (
           Criticality,
           GeneralisedHopf,
           criticality_along,
           lyapunov_coefficient,
           mms_coefficients,
)
from .curves import delay_switches, gain_delay_curves, hopf_curves
from .equilibria import EquilibriumBranch, EquilibriumFold, equilibrium_branch, equilibrium_near
from .hopf import hopf_points
from .orbits import (
           DangerChart,
           DangerVerification,
           FoldCurve,
           Orbit,
           OrbitBranch,
           OrbitSolveError,
           danger_zone,
           fold_curve,
           from_simulation,
           orbit_branch,
           verify_danger,
)
from .spectrum import CountNotCertified, count_unstable, crossing_direction, linearization, rightmost_roots

__all__ = ["Criticality", "DangerChart", "FoldCurve", "Orbit", "OrbitBranch", "OrbitSolveError",
           "danger_zone", "fold_curve", "from_simulation", "orbit_branch", "GeneralisedHopf",
           "HopfCurve", "HopfPoint", "StabilityChart", "count_unstable",
           "criticality_along", "crossing_direction", "delay_switches", "gain_delay_curves", "hopf_curves",
           "hopf_points", "linearization", "lyapunov_coefficient", "mms_coefficients", "rightmost_roots",
           "stability_chart", "stability_surface"]
__all__ += ["DangerVerification", "verify_danger"]
__all__ += ["CountNotCertified"]
__all__ += ["EquilibriumBranch", "EquilibriumFold", "equilibrium_branch", "equilibrium_near"]
