gpmpc_add_test(test_skill LABELS mpc
  SOURCES test_skill_controller.cpp test_controller_shapes.cpp test_paper_skills.cpp test_world.cpp)
# The shape test compares the built list with the build option (its ';'
# as ',' here: a definition cannot hold a CMake list separator).
string(REPLACE ";" "," gpmpc_shapes_text "${GPMPC_CONTROLLER_SHAPES}")
target_compile_definitions(test_skill PRIVATE GPMPC_TEST_CONTROLLER_SHAPES="${gpmpc_shapes_text}")
