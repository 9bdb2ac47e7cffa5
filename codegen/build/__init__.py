"""The build room: derive and emit every model into ``generated/``, compile with CMake, load extensions.

Files: ``pipeline`` (the derive -> emit chain, staleness), ``compile`` (CMake,
content-hashed, in place into ``codegen/_lib/``), ``extension`` (finding the
compiled module of a model at run time).
May import: ``emit``, ``derive``, ``models``, ``model``.  Run-time rooms import
only ``build.extension`` (which needs no SymPy).
"""
