"""Which parameter switches each delayed term off exactly: the delay gates of a model.

For delay ``tau_k`` the gate is a parameter ``p_l`` such that every entry of
``d f / d u(t - tau_k)`` is identically zero when ``p_l = 0`` (for the
flagship, the feedback gain ``Kc``).  The integrator then skips the delayed
lookups and ``jac_ud`` when every gate is closed, without changing a digit of
the result.  The test is structural (substitution, no simplification), so a
gate is only reported when it is certain.
"""

from __future__ import annotations

import sympy as sp

from ..model import DDEModel

__all__ = ["GATE_NEVER", "GATE_NONE", "delay_gates"]

#: No parameter switches the delayed terms off.
GATE_NONE = -1
#: The delayed terms vanish for every parameter value (f does not depend on this delay).
GATE_NEVER = -2


def delay_gates(model: DDEModel) -> list[int]:
    """One entry per delay: the index of its gate parameter, ``GATE_NONE`` or ``GATE_NEVER``."""
    gates = []
    for d in model.delays:
        entries = [e for e in (sp.diff(f, s) for f in model.rhs for s in model.delayed_symbols(d))
                   if e != 0]
        if not entries:
            gates.append(GATE_NEVER)
            continue
        gate = GATE_NONE
        for idx, p in enumerate(model.params):
            if p.name == d:
                continue
            if all(e.subs(p.symbol, 0) == 0 for e in entries):
                gate = idx
                break
        gates.append(gate)
    return gates
