"""The derive room (build time): SymPy derivations of a model.

``linear`` (equilibrium, Jacobians, characteristic matrix and function,
crossing polynomial, delay formula, closed-form (Kc, T) Hopf curves), ``mms``
(the multiple-scales expansion to third order: alpha, beta, the slow flow),
``formulas`` (the named formulas written to ``generated/<model>/formulas/``).
May import: ``models``, ``model``; never the compiled extension or a run-time room.
"""
