# gpmpc::core — the controller's mathematics, with no I/O: the Gaussian
# process over time (gp/), arm models (model/), condensed MPC (mpc/), the
# active-set QP solver (qp/) and skills as data with their run-time
# controller (skill/). Each room keeps its sources in src/<room>/. Its
# checked twin (cmake/GpmpcComponent.cmake) turns Eigen's runtime
# allocation check and assertions on for the tests.
file(GLOB gpmpc_core_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cpp)
gpmpc_add_component(core
  SOURCES ${gpmpc_core_sources}
  PUBLIC Eigen3::Eigen
  CHECKED_DEFINITIONS EIGEN_RUNTIME_NO_MALLOC
  CHECKED_OPTIONS -UNDEBUG)
