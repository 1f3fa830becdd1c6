# fuzz/ — libFuzzer targets for every parser of outside input: the ARM_STATE
# check of the daemon, the ARM_COMMAND rules of the simulator, the TOML
# configuration, the demonstration CSV and MAT readers, skill files and the
# daemon's skill requests. Built with
# GPMPC_FUZZ=ON under clang, on top of ASan and UBSan (README.md here;
# tools/ci/fuzz.sh builds and runs them).
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)

# gpmpc_add_fuzzer(<name> SOURCES <file>... [LIBRARIES <lib>...])
function(gpmpc_add_fuzzer name)
  cmake_parse_arguments(arg "" "" "SOURCES;LIBRARIES" ${ARGN})
  add_executable(${name} ${arg_SOURCES})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(${name} PRIVATE ${arg_LIBRARIES})
  # libFuzzer's main and its instrumentation of this file.
  target_compile_options(${name} PRIVATE -fsanitize=fuzzer)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
  gpmpc_set_warnings(${name})
  list(APPEND gpmpc_fuzzers ${name})
  set(gpmpc_fuzzers ${gpmpc_fuzzers} PARENT_SCOPE)
endfunction()

# libFuzzer's guidance is compiled into the sources each component marks
# FUZZ_GUIDED (cmake/GpmpcComponent.cmake): all of setup and the daemon, the
# simulator's command rules and parameter files, core's skill and arm
# validation.
set(gpmpc_fuzzers "")
gpmpc_add_fuzzer(gpmpc-fuzz-arm-state SOURCES fuzz_arm_state.cpp LIBRARIES gpmpc::daemon)
gpmpc_add_fuzzer(gpmpc-fuzz-arm-command SOURCES fuzz_arm_command.cpp LIBRARIES gpmpc::sim)
gpmpc_add_fuzzer(gpmpc-fuzz-config SOURCES fuzz_config.cpp LIBRARIES gpmpc::setup)
gpmpc_add_fuzzer(gpmpc-fuzz-demonstrations-csv SOURCES fuzz_demonstrations_csv.cpp
  LIBRARIES gpmpc::setup)
gpmpc_add_fuzzer(gpmpc-fuzz-demonstrations-mat SOURCES fuzz_demonstrations_mat.cpp
  LIBRARIES gpmpc::setup)
gpmpc_add_fuzzer(gpmpc-fuzz-skill-file SOURCES fuzz_skill_file.cpp LIBRARIES gpmpc::setup)
gpmpc_add_fuzzer(gpmpc-fuzz-skill-payload SOURCES fuzz_skill_payload.cpp LIBRARIES gpmpc::setup)
gpmpc_add_fuzzer(gpmpc-fuzz-skill-request SOURCES fuzz_skill_request.cpp
  LIBRARIES gpmpc::daemon spdlog::spdlog)

# Writes the committed seed corpora (fuzz/corpus/); an ordinary program.
add_executable(gpmpc-fuzz-make-seeds make_seeds.cpp)
target_include_directories(gpmpc-fuzz-make-seeds PRIVATE
  ${CMAKE_CURRENT_SOURCE_DIR} ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(gpmpc-fuzz-make-seeds PRIVATE gpmpc::setup gpmpc::daemon gpmpc::lcmtypes PkgConfig::MATIO)
# The arm file skill of the skill file seeds.
target_compile_definitions(gpmpc-fuzz-make-seeds PRIVATE GPMPC_OWN_ARM_DIR="${PROJECT_SOURCE_DIR}/docs/own-arm")
gpmpc_set_warnings(gpmpc-fuzz-make-seeds)

# `cmake --build build-fuzz --target gpmpc-fuzzers` builds only these.
add_custom_target(gpmpc-fuzzers DEPENDS ${gpmpc_fuzzers} gpmpc-fuzz-make-seeds)
