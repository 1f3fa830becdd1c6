# The Catch2 test suite. Each test binary carries CTest labels per
# component (gp, qp, model, mpc, sim, daemon, lasa, fault, alloc, sweep): `ctest -L gp`.
find_package(Catch2 2 REQUIRED)
include(Catch)

# Replaces the global operator new/delete with a counting one, so a test
# can prove that a call allocates nothing (see support/allocation_counter.hpp).
add_library(gpmpc_test_support OBJECT support/allocation_counter.cpp)
target_include_directories(gpmpc_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gpmpc_test_support PUBLIC Catch2::Catch2 Eigen3::Eigen)
gpmpc_set_warnings(gpmpc_test_support)

# gpmpc_add_test(<name> LABELS <label>... SOURCES <file>... [LIBRARIES <lib>...])
# Tests link the components' libraries, never other components' sources.
# Built as the rest of the tree is: in the checked build
# (GPMPC_CHECKED_BUILD) with Eigen's allocation check and assertions.
function(gpmpc_add_test name)
  cmake_parse_arguments(arg "" "" "LABELS;SOURCES;LIBRARIES" ${ARGN})
  add_executable(${name} ${arg_SOURCES})
  target_link_libraries(${name} PRIVATE
    gpmpc_test_support gpmpc::core ${arg_LIBRARIES} Catch2::Catch2WithMain)
  target_compile_definitions(${name} PRIVATE
    GPMPC_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  gpmpc_set_warnings(${name})
  # --warn NoTests: a test whose name selects no test case fails instead of
  # passing empty. A case that cannot run here prints the marker of
  # support/skip.hpp and is reported as skipped.
  set_property(GLOBAL APPEND PROPERTY GPMPC_TEST_PROGRAMS ${name})
  catch_discover_tests(${name} EXTRA_ARGS --warn NoTests TEST_LIST ${name}_TESTS
    PROPERTIES SKIP_REGULAR_EXPRESSION "GPMPC_TEST_SKIPPED")
  # The labels are set when ctest has read the discovered tests: a list
  # given to discovery's PROPERTIES keeps only its first label.
  set(label_file "${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake")
  file(WRITE "${label_file}"
    "if(${name}_TESTS)\n  set_tests_properties(\${${name}_TESTS} PROPERTIES LABELS \"${arg_LABELS}\")\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES "${label_file}")
endfunction()

# The counter itself: it must count, also under a sanitizer's malloc.
gpmpc_add_test(test_allocation_counter LABELS alloc SOURCES support/test_allocation_counter.cpp)

foreach(room core/gp core/qp core/model core/mpc core/skill setup arms sim lcm daemon experiment lasa fault sweep security record walkthrough)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${room}/CMakeLists.txt)
    add_subdirectory(${room})
  endif()
endforeach()

# The dependency directions (core -> setup -> {daemon, sim, experiment} ->
# tools), on the sources; its self-test plants one violation of each rule.
find_package(Python3 REQUIRED COMPONENTS Interpreter)
add_test(NAME dependency_directions
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/architecture/check_dependencies.py ${PROJECT_SOURCE_DIR})
add_test(NAME dependency_directions_self_test
  COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/architecture/check_dependencies.py --self-test)
set_tests_properties(dependency_directions dependency_directions_self_test PROPERTIES LABELS architecture)

# One layout: every C++ file as .clang-format lays it out.
find_program(GPMPC_CLANG_FORMAT NAMES clang-format-14 clang-format REQUIRED)
add_test(NAME clang_format
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/architecture/check_format.sh ${PROJECT_SOURCE_DIR} ${GPMPC_CLANG_FORMAT})
add_test(NAME clang_format_self_test
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/architecture/check_format.sh --self-test ${PROJECT_SOURCE_DIR}
          ${GPMPC_CLANG_FORMAT})
set_tests_properties(clang_format clang_format_self_test PROPERTIES LABELS architecture)

# gpmpc-tested: every program the suite runs, and nothing else (the
# benchmarks, the demo and the QP benchmark are not run by a test); the
# sanitizer job (tools/ci/sanitizers.sh) builds only this.
get_property(gpmpc_test_programs GLOBAL PROPERTY GPMPC_TEST_PROGRAMS)
foreach(program daemon_status_probe sim_command_responder lcm_log_probe
                gpmpc-sim gpmpc-daemon gpmpc-experiment gpmpc-fault-inject gpmpc-keygen gpmpc-sweep gpmpc_lcmtypes_jar
                gpmpc-skill gpmpc-record gpmpc-lcm-echo)
  if(TARGET ${program})
    list(APPEND gpmpc_test_programs ${program})
  endif()
endforeach()
add_custom_target(gpmpc-tested DEPENDS ${gpmpc_test_programs})
