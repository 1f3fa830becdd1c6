# The controller's tests run the simulator's integrator in process.
gpmpc_add_test(test_mpc LABELS mpc SOURCES
  test_condensed_cost.cpp
  test_gp_mpc.cpp
  LIBRARIES gpmpc::sim)
