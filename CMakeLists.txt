cmake_minimum_required(VERSION 3.18)
project(codegen LANGUAGES C)

# One extension module: the C core (csrc/) + the emitted kernels of every model
# in DDE_GENERATED_DIR (generated/ by default) + the CPython glue.
# `python -m codegen build --model FILE` configures this same project with
# another DDE_GENERATED_DIR and DDE_MODULE_NAME for a user's model.
set(DDE_MODULE_NAME "_dde" CACHE STRING "name of the extension module")
set(DDE_GENERATED_DIR "${CMAKE_CURRENT_SOURCE_DIR}/generated" CACHE PATH "folder of emitted kernels")
option(DDE_BUILD_TESTS "build the pure-C core test program" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()
set(CMAKE_C_STANDARD 99)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)

find_package(Python COMPONENTS Interpreter Development.Module REQUIRED)

# The integration core: no Python headers, testable from C alone.
add_library(dde_core STATIC
  csrc/dde_solver.c csrc/dde_history.c csrc/dde_linalg.c csrc/dde_dopri5.c csrc/dde_rodas.c
  csrc/dde_char.c csrc/dde_hopf.c csrc/dde_chart.c csrc/dde_dense.c csrc/dde_orbit.c
  csrc/dde_tangent.c csrc/dde_settle.c)
target_include_directories(dde_core PUBLIC csrc)
if(CMAKE_C_COMPILER_ID MATCHES "GNU|Clang")
  target_compile_options(dde_core PRIVATE -Wall -Wextra)
endif()
find_library(MATH_LIB m)
if(MATH_LIB)
  target_link_libraries(dde_core PUBLIC ${MATH_LIB})
endif()

file(GLOB DDE_KERNEL_SOURCES CONFIGURE_DEPENDS
  "${DDE_GENERATED_DIR}/*/*_casadi.c" "${DDE_GENERATED_DIR}/*/*_model.c")
if(NOT DDE_KERNEL_SOURCES OR NOT EXISTS "${DDE_GENERATED_DIR}/registry.c")
  message(FATAL_ERROR "no emitted kernels in ${DDE_GENERATED_DIR}: run `python -m codegen build`")
endif()

Python_add_library(${DDE_MODULE_NAME} MODULE WITH_SOABI
  csrc/dde_pymodule.c csrc/dde_py_common.c csrc/dde_py_integrate.c csrc/dde_py_stability.c
  csrc/dde_py_charts.c csrc/dde_py_mms.c csrc/dde_py_orbit.c
  csrc/dde_py_lyapunov.c csrc/dde_py_settle.c
  "${DDE_GENERATED_DIR}/registry.c" ${DDE_KERNEL_SOURCES})
target_compile_definitions(${DDE_MODULE_NAME} PRIVATE DDE_MODULE_NAME=${DDE_MODULE_NAME})
target_link_libraries(${DDE_MODULE_NAME} PRIVATE dde_core)
install(TARGETS ${DDE_MODULE_NAME} DESTINATION codegen)
# An installed package compiles user models itself: it carries this file and the C core
# (codegen/_src, found by codegen.build.compile.source_root).
install(FILES CMakeLists.txt DESTINATION codegen/_src)
install(DIRECTORY csrc/ DESTINATION codegen/_src/csrc FILES_MATCHING PATTERN "*.c" PATTERN "*.h")

if(DDE_BUILD_TESTS)
  add_executable(test_dde_core tests/c/test_dde_core.c)
  target_link_libraries(test_dde_core PRIVATE dde_core)
endif()
