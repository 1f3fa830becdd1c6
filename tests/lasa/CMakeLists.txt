# The LASA tests: readers, statistics, the workspace mapping and a short
# closed loop. Those that need the dataset skip (with a warning) without it.
gpmpc_add_test(test_lasa LABELS lasa SOURCES
  test_demonstration_readers.cpp
  test_demonstration_statistics.cpp
  test_lasa_skills.cpp
  LIBRARIES gpmpc::experiment)

# GShape through gpmpc-sim + gpmpc-daemon over LCM in lock-step (inside a
# private network namespace) equals the in-process run; skipped without the
# dataset.
if(TARGET gpmpc-sim AND TARGET gpmpc-daemon AND TARGET gpmpc-experiment)
  add_test(NAME lasa_over_lcm
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lasa_over_lcm.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
            ${PROJECT_SOURCE_DIR}/../shared/data/lasa/mat)
  set_tests_properties(lasa_over_lcm PROPERTIES LABELS "lasa;daemon" TIMEOUT 300 SKIP_RETURN_CODE 77)
endif()

# The skill of any arm learned from demonstrations (core/skill/demonstration_skill.hpp),
# and the example of docs/own-skill run in closed loop.
gpmpc_add_test(test_demonstration_skill LABELS lasa SOURCES
  test_demonstration_skill.cpp
  test_own_skill_closed_loop.cpp
  LIBRARIES gpmpc::experiment)
target_compile_definitions(test_demonstration_skill PRIVATE GPMPC_OWN_ARM_DIR="${PROJECT_SOURCE_DIR}/docs/own-arm"
  GPMPC_OWN_SKILL_DIR="${PROJECT_SOURCE_DIR}/docs/own-skill")
