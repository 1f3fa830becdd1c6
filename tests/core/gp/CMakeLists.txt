gpmpc_add_test(test_gp LABELS gp SOURCES
  test_time_gp.cpp
  test_horizon_schedule.cpp
  test_hyperparameter_fit.cpp)
