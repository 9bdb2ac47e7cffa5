"""The paper room: the reproduction of the paper's analyses for P0, as named steps.

Each step module computes, draws and reports (``friction_loops``,
``hopf_tables``, ``charts``, ``surface``, ``reentrant``, ``histories``,
``diagrams``, ``findings``); ``reproduce`` runs them in order; ``figures``
holds drawing shared with the ``chart``/``surface`` commands.
May import: ``sweep``, ``analysis``, ``simulate`` and the rooms below them; never ``cli``.
"""

from .reproduce import reproduce

__all__ = ["reproduce"]
