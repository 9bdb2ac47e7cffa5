cmake_minimum_required(VERSION 3.18)
project(codegen LANGUAGES C)
# The compiled extension (csrc/ + generated/ kernels) is added here by the
# kernels/integration-core work; until then the package is pure Python.
