"""The emit room (build time): derived formulas -> files in ``generated/``.

``formulas`` (LaTeX ``.tex`` and exact ``.srepr``), ``casadi_emit`` (SymPy ->
CasADi -> C: rhs, ``jac_u``, ``jac_ud``, characteristic coefficients,
directional derivatives), ``mms_emit`` (the MMS kernel), ``kernels`` with
``templates/`` (Jinja2: the ``dde_model`` table of ``csrc/dde_kernel.h``, the registry).
May import: ``derive``, ``models``, ``model``; never the compiled extension or a run-time room.
"""
