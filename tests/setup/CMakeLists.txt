# Tests of setup/: the configuration (read, written, warned about), the
# catalogue of built-in skills and the files of config/. Labelled daemon
# too: the configuration is what the daemon (and the simulator) start from.
gpmpc_add_test(test_config LABELS setup daemon
  SOURCES test_config.cpp test_config_arm.cpp
  LIBRARIES gpmpc::setup)
target_compile_definitions(test_config PRIVATE GPMPC_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  GPMPC_ARMS_DIR="${PROJECT_SOURCE_DIR}/arms" GPMPC_OWN_ARM_DIR="${PROJECT_SOURCE_DIR}/docs/own-arm")

# Sweep files: their expansion into runs and their errors.
gpmpc_add_test(test_sweep LABELS setup sweep
  SOURCES test_sweep.cpp
  LIBRARIES gpmpc::setup)

# Skill files (setup/skill_file.hpp): loaded skills run bit-identically to
# trained ones, and every damaged or foreign file is refused.
gpmpc_add_test(test_skill_file LABELS setup skill
  SOURCES test_skill_file.cpp
  LIBRARIES gpmpc::setup)
target_compile_definitions(test_skill_file PRIVATE GPMPC_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  GPMPC_OWN_ARM_DIR="${PROJECT_SOURCE_DIR}/docs/own-arm")
# The program: train, its overwrite refusal, info.
if(TARGET gpmpc-skill)
  add_test(NAME skill_tool COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/skill_tool.sh $<TARGET_FILE:gpmpc-skill>
    ${PROJECT_SOURCE_DIR}/config)
  set_tests_properties(skill_tool PROPERTIES LABELS "setup;skill" TIMEOUT 300)
endif()

# Base "demonstrations", [skill] name and [skill.gp] fit; the examples of docs/own-skill.
gpmpc_add_test(test_config_demonstrations LABELS setup lasa
  SOURCES test_config_demonstrations.cpp
  LIBRARIES gpmpc::setup)
target_compile_definitions(test_config_demonstrations PRIVATE GPMPC_OWN_SKILL_DIR="${PROJECT_SOURCE_DIR}/docs/own-skill"
  GPMPC_OWN_ARM_DIR="${PROJECT_SOURCE_DIR}/docs/own-arm")

# make_example_demos.py writes the committed example CSVs byte for byte.
add_test(NAME own_skill_example_demos
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_example_demos.sh ${PROJECT_SOURCE_DIR}/docs/own-skill)
set_tests_properties(own_skill_example_demos PROPERTIES LABELS "setup;lasa" SKIP_RETURN_CODE 77)

# The daemon builds the example skill at load and prints it.
if(TARGET gpmpc-daemon)
  add_test(NAME own_skill_print_config
    COMMAND gpmpc-daemon --config ${PROJECT_SOURCE_DIR}/docs/own-skill/reach.toml --print-config)
  set_tests_properties(own_skill_print_config PROPERTIES LABELS "setup;lasa;daemon"
    PASS_REGULAR_EXPRESSION "base = \"demonstrations\".*name = \"reach\".*space = \"joint\"")
endif()
