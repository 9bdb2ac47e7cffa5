"""Friction-induced vibrations under time-delayed feedback: symbolic model to compiled analysis.

The house has one room per concern and the arrows run one way.  Build time:
``models`` <- ``derive`` (SymPy) <- ``emit`` (CasADi, Jinja2 -> ``generated/``)
<- ``build`` (CMake).  Run time: ``cli`` -> ``paper`` -> ``sweep`` -> ``analysis``
-> ``simulate`` -> ``build.extension`` -> the compiled C core.  This module
exports the public API documented in the README.
"""

import sys as _sys

if _sys.argv[:1] == ["-m"]:  # `python -m codegen`: Ctrl-C or kill during the imports below: exit 130 or 143
    from .startup import quiet_start as _quiet_start

    _quiet_start()

from . import models
from .analysis import (
    CountNotCertified,
    DangerChart,
    DangerVerification,
    FoldCurve,
    HopfCurve,
    HopfPoint,
    Orbit,
    OrbitBranch,
    StabilityChart,
    count_unstable,
    criticality_along,
    danger_zone,
    delay_switches,
    fold_curve,
    from_simulation,
    gain_delay_curves,
    hopf_curves,
    hopf_points,
    lyapunov_coefficient,
    mms_coefficients,
    orbit_branch,
    rightmost_roots,
    stability_chart,
    stability_surface,
    verify_danger,
)
from .analysis.equilibria import EquilibriumBranch, equilibrium_branch, equilibrium_near
from .model import Constraint, DDEModel, Param, delayed_symbol, param_symbol, state_symbol
from .models import FrictionLaw, friction_oscillator, get_model
from .simulate import DDEResult, DenseSolution, LyapunovResult, equilibrium, integrate, lyapunov_exponents
from .sweep import HopfTask, SimulationTask, bifurcation_sweep, run_sweep
from .sweep.basin import BasinResult, BasinTask, basin_map, basin_stability

__all__ = [
    "Constraint", "DangerChart", "FoldCurve", "Orbit", "OrbitBranch", "danger_zone", "fold_curve",
    "from_simulation", "orbit_branch",
    "DDEModel", "DDEResult", "DenseSolution", "FrictionLaw", "HopfCurve", "HopfPoint",
    "HopfTask", "LyapunovResult", "Param", "SimulationTask", "StabilityChart", "bifurcation_sweep",
    "CountNotCertified", "count_unstable",
    "criticality_along", "delay_switches", "delayed_symbol", "equilibrium", "friction_oscillator",
    "gain_delay_curves", "get_model", "hopf_curves", "hopf_points", "integrate", "lyapunov_coefficient",
    "lyapunov_exponents",
    "mms_coefficients", "models", "param_symbol", "rightmost_roots", "run_sweep", "stability_chart",
    "stability_surface", "state_symbol",
]
__all__ += ["DangerVerification", "verify_danger"]
__all__ += ["EquilibriumBranch", "equilibrium_branch", "equilibrium_near"]
__all__ += ["BasinResult", "BasinTask", "basin_map", "basin_stability"]
