gpmpc_add_test(test_skill LABELS mpc
  SOURCES test_skill_controller.cpp test_controller_shapes.cpp test_paper_skills.cpp test_world.cpp)
