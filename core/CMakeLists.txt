# gpmpc::core — the controller's mathematics, with no I/O: the Gaussian
# process over time (gp/), arm models (model/), condensed MPC (mpc/), the
# active-set QP solver (qp/) and skills as data with their run-time
# controller (skill/). Each room keeps its sources in src/<room>/.
file(GLOB gpmpc_core_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cpp)
gpmpc_add_component(core
  SOURCES ${gpmpc_core_sources}
  # What validates skills, worlds and arm parameters read from outside; not
  # the GP, the QP, the controller or the dynamics.
  FUZZ_GUIDED src/skill/world.cpp src/skill/skill_controller.cpp src/skill/paper_skills.cpp
              src/model/model_error.cpp src/model/serial_arm_parameters.cpp src/model/wam4_parameters.cpp
  PUBLIC Eigen3::Eigen)
