cmake_minimum_required(VERSION 3.20)
project(gpmpc VERSION 0.1.0 LANGUAGES CXX)

# Release unless the caller asked otherwise: the controller's timing only
# means something when optimised.
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

# Every executable lands in build/bin/ and is called gpmpc-*.
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/bin)
set(CMAKE_LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)
set(CMAKE_ARCHIVE_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/lib)

if(DEFINED ENV{CI})
  set(gpmpc_werror_default ON)
else()
  set(gpmpc_werror_default OFF)
endif()
option(GPMPC_WARNINGS_AS_ERRORS "Treat compiler warnings as errors (on under CI)" ${gpmpc_werror_default})
option(GPMPC_BUILD_TESTS "Build the Catch2 test suite" ON)
option(GPMPC_BUILD_BENCHMARKS "Build the benchmarks" ON)
# The checked build: every target with Eigen's runtime allocation check,
# which makes the tests' NoAllocationGuard (tests/support) catch Eigen's
# own mallocs too, and with assertions on. One whole tree, because inline
# Eigen code must agree in every translation unit of a binary; the
# sanitizer job (tools/ci/sanitizers.sh) is this build. Off by default:
# the default build is the one whose programs are timed.
option(GPMPC_CHECKED_BUILD
  "Compile every target with EIGEN_RUNTIME_NO_MALLOC and assertions on (the sanitizer job's build)" OFF)
if(GPMPC_CHECKED_BUILD)
  add_compile_definitions(EIGEN_RUNTIME_NO_MALLOC)
  add_compile_options(-UNDEBUG)
endif()

option(GPMPC_FUZZ "Build the libFuzzer targets of fuzz/ (clang; implies ASan and UBSan)" OFF)

# Eigen and the QP solver's kernels run about 1.2-1.5x faster with the build
# machine's vector instructions (AVX2, AVX-512, FMA) than with x86-64's
# baseline SSE2 (the fastest of 5 solves on the shared QP sequences; figures
# in core/include/gpmpc/core/qp/README.md). Off by default, so that the
# binaries run on any x86-64 machine. It applies to every target at once:
# code built with and without it must not be mixed, as Eigen's object
# layout depends on it.
option(GPMPC_NATIVE_ARCH "Compile for the build machine's CPU (-march=native); the binaries may not run elsewhere" OFF)
if(GPMPC_NATIVE_ARCH)
  include(CheckCXXCompilerFlag)
  check_cxx_compiler_flag(-march=native gpmpc_compiler_has_march_native)
  if(NOT gpmpc_compiler_has_march_native)
    message(FATAL_ERROR "GPMPC_NATIVE_ARCH: ${CMAKE_CXX_COMPILER_ID} does not accept -march=native")
  endif()
  add_compile_options(-march=native)
  # GCC 12 reports -W(maybe-)uninitialized and -Warray-bounds inside its own
  # AVX-512 intrinsics (avx512fintrin.h) when it inlines Eigen's vectorised
  # code, about 2300 times in a full build. They are off with this option
  # only; the default build (the one CI runs, with -Werror) still checks
  # the same code for them.
  if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    add_compile_options(-Wno-maybe-uninitialized -Wno-uninitialized -Wno-array-bounds)
  endif()
endif()

include(cmake/GpmpcWarnings.cmake)
include(cmake/GpmpcSanitizers.cmake)
include(cmake/GpmpcComponent.cmake)

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(spdlog REQUIRED)
find_package(PkgConfig REQUIRED)

# One direction: core -> setup -> {daemon, sim, experiment} -> tools
# (tests/architecture checks the includes).
add_subdirectory(core)
add_subdirectory(lcmtypes)
add_subdirectory(setup)
add_subdirectory(sim)
add_subdirectory(daemon)
add_subdirectory(experiment)
add_subdirectory(tools)

if(GPMPC_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(GPMPC_FUZZ)
  add_subdirectory(fuzz)
endif()
