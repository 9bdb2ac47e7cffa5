"""The sweep room: a task over many parameter points, journaled, resumable, local or on Dask.

:func:`run_sweep` turns parameter points into calls ``task(point) -> {name: scalar}``
and collects the results into a self-describing :class:`xarray.Dataset`.  Points
run on local threads by default (the compiled integrator releases the GIL, so
threads run in parallel and give results identical to serial calls) or on a
Dask cluster.  With ``out=`` every finished point is appended to a journal
(``out + ".partial.jsonl"``, one JSON line per point, flushed and fsynced); a
rerun with the same ``out`` reads the finished points back instead of
recomputing them, and the complete NetCDF file replaces the journal
atomically at the end.

The task protocol
-----------------
A task is any picklable callable ``task(point: dict) -> dict[str, scalar]``
(scalars: ``float``, ``int`` or ``bool``; every point must return the same
names).  Optional attributes make the sweep self-describing and validated:

``model``
    A model name (or :class:`~codegen.model.DDEModel`): point names are
    checked against ``model.param_names`` and values validated by
    ``model.resolve`` before anything runs; the dataset records the model name
    and every fixed parameter value.
``params``
    Fixed parameter overrides that the task applies under each point.
``describe()``
    A JSON-serialisable description of the task; it identifies the sweep in
    the journal and in the dataset.  Without it, a dataclass is described by
    its fields, a function by its qualified name, anything else by ``repr``.
``validate(point)``
    Extra checks, called for every point before anything runs.

:class:`SimulationTask` (amplitudes of a simulation from the equilibrium plus a
perturbation) and :class:`HopfTask` (Hopf points along a parameter) are ready
tasks.  :func:`bifurcation_sweep` is the sequential counterpart: numerical
continuation of the attractor in one parameter, up and down, showing
hysteresis where a stable equilibrium and a cycle coexist.

Files: ``engine`` (:func:`run_sweep`), ``plan`` (points), ``journal`` (resume),
``backends`` (threads, Dask), ``progress``, ``dataset``, ``describe`` (sweep
identity), ``tasks`` (ready tasks), ``bifurcation`` (:func:`bifurcation_sweep`), ``points`` (one
point of it: the past extended along a delay, never settled on an unstable equilibrium).
May import: ``analysis``, ``simulate`` and the rooms below them; never ``paper`` or ``cli``.
"""

from .bifurcation import bifurcation_sweep
from .engine import run_sweep
from .journal import journal_path
from .tasks import HopfTask, SimulationTask

__all__ = ["HopfTask", "SimulationTask", "bifurcation_sweep", "journal_path", "run_sweep"]
