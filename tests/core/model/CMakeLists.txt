gpmpc_add_test(test_model LABELS model SOURCES
  test_planar_two_link_arm.cpp
  test_serial_arm_properties.cpp
  test_wam4_model.cpp
  test_model_error.cpp
  test_model_allocation.cpp
  test_joint_chain.cpp
  test_inertial_regressor.cpp
  test_parameter_estimator.cpp)
