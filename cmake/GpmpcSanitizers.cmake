# GPMPC_SANITIZE: a comma-separated list of sanitizers ("address,undefined")
# applied to every target of the build, libraries, executables and tests
# alike, so that no object file escapes the check. Empty (the default) adds
# nothing. tools/ci/sanitizers.sh is the build that uses it.
#
# GPMPC_FUZZ builds the fuzz targets of fuzz/ and turns on ASan and UBSan
# when no sanitizer was chosen: a fuzzer without them finds only crashes.
# libFuzzer's guidance, GPMPC_FUZZ_GUIDANCE (edge coverage as inline 8-bit
# counters and the PC table, and comparison tracing, which lets it guess
# magic values), goes only on the code that reads outside input or
# validates it: each component names those sources (FUZZ_GUIDED,
# cmake/GpmpcComponent.cmake). Not on the numeric kernels, where it is work
# in every loop: the suite runs in the same tree (tools/ci/sanitizers.sh)
# and would be several times slower.
set(GPMPC_SANITIZE "" CACHE STRING
  "Sanitizers for every target, comma-separated (e.g. address,undefined); empty for none")

if(GPMPC_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID STREQUAL "Clang")
    message(FATAL_ERROR "GPMPC_FUZZ needs clang (libFuzzer): configure with -DCMAKE_CXX_COMPILER=clang++-14")
  endif()
  if(NOT GPMPC_SANITIZE)
    set(GPMPC_SANITIZE "address,undefined" CACHE STRING "" FORCE)
  endif()
  set(GPMPC_FUZZ_GUIDANCE -fsanitize-coverage=inline-8bit-counters,pc-table,trace-cmp)
endif()

if(GPMPC_SANITIZE)
  # Frame pointers give ASan's fast unwinder whole stacks; undefined
  # behaviour aborts instead of printing and going on, so a test fails on it.
  set(gpmpc_sanitize_flags -fsanitize=${GPMPC_SANITIZE} -fno-omit-frame-pointer)
  if(GPMPC_SANITIZE MATCHES "undefined")
    list(APPEND gpmpc_sanitize_flags -fno-sanitize-recover=undefined)
  endif()
  add_compile_options(${gpmpc_sanitize_flags})
  add_link_options(-fsanitize=${GPMPC_SANITIZE})
  message(STATUS "gpmpc: sanitizers ${GPMPC_SANITIZE} on every target")
endif()

# gpmpc_lcm_subscriber(<target>): for targets that subscribe through LCM's
# C++ member-function wrapper (lcm::LCM::subscribe with a handler object).
# GCC 12's vptr check reports every message dispatched by that wrapper
# (lcm-cpp-impl.hpp, LCMMHSubscription::cb_func) as an access to an object
# of the wrong dynamic type, also in a ten-line correct program; clang's
# does not. Only those targets drop the vptr check, and only under GCC.
function(gpmpc_lcm_subscriber target)
  if(GPMPC_SANITIZE MATCHES "undefined" AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
    target_compile_options(${target} PRIVATE -fno-sanitize=vptr)
  endif()
endfunction()
