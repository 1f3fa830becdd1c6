# The Catch2 test suite. Each test binary carries CTest labels per
# component (gp, qp, model, mpc, sim, daemon, lasa, fault, alloc): `ctest -L gp`.
find_package(Catch2 2 REQUIRED)
include(Catch)

# Replaces the global operator new/delete with a counting one, so a test
# can prove that a call allocates nothing (see support/allocation_counter.hpp).
add_library(gpmpc_test_support OBJECT support/allocation_counter.cpp)
target_include_directories(gpmpc_test_support PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(gpmpc_test_support PUBLIC Catch2::Catch2 Eigen3::Eigen)
gpmpc_set_warnings(gpmpc_test_support)

if(TARGET gpmpc::core_checked)
  set(GPMPC_TEST_CORE gpmpc::core_checked)
else()
  set(GPMPC_TEST_CORE gpmpc::core)
endif()

# gpmpc_add_test(<name> LABELS <label>... SOURCES <file>... [LIBRARIES <lib>...])
function(gpmpc_add_test name)
  cmake_parse_arguments(arg "" "" "LABELS;SOURCES;LIBRARIES" ${ARGN})
  add_executable(${name} ${arg_SOURCES})
  target_link_libraries(${name} PRIVATE
    gpmpc_test_support ${GPMPC_TEST_CORE} ${arg_LIBRARIES} Catch2::Catch2WithMain)
  target_compile_definitions(${name} PRIVATE
    GPMPC_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
  # Test binaries keep their assertions: Eigen's allocation check is one.
  target_compile_options(${name} PRIVATE -UNDEBUG)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  gpmpc_set_warnings(${name})
  # --warn NoTests: a test whose name selects no test case fails instead of
  # passing empty. A case that cannot run here prints the marker of
  # support/skip.hpp and is reported as skipped.
  catch_discover_tests(${name} EXTRA_ARGS --warn NoTests PROPERTIES LABELS "${arg_LABELS}"
    SKIP_REGULAR_EXPRESSION "GPMPC_TEST_SKIPPED")
endfunction()

# The counter itself: it must count, also under a sanitizer's malloc.
gpmpc_add_test(test_allocation_counter LABELS alloc SOURCES support/test_allocation_counter.cpp)

foreach(room core/gp core/qp core/model core/mpc core/skill sim lcm daemon experiment lasa fault)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${room}/CMakeLists.txt)
    add_subdirectory(${room})
  endif()
endforeach()
