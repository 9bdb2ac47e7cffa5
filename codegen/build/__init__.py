"""The build room: derive and emit every model into ``generated/``, compile with CMake, load extensions.

Files: ``pipeline`` (the derive -> emit chain, staleness), ``compile`` (CMake,
content-hashed: a checkout's built-in models into ``codegen/_lib/``, everything else
into the per-user build folder :func:`codegen.outputs.build_dir`; the C sources from
the checkout or an installed package's ``codegen/_src``), ``extension`` (finding the
compiled module of a model at run time).
May import: ``emit``, ``derive``, ``models``, ``model``.  Run-time rooms import
only ``build.extension`` (which needs no SymPy).
"""
