# The arm files (arms/, docs/own-arm/) read by setup's URDF reader: against
# the built-in models, with every refusal, and their dynamics against
# Orocos KDL. KDL and kdl_parser are test dependencies only, linked here.
set(gpmpc_arm_dirs
  GPMPC_ARMS_DIR="${PROJECT_SOURCE_DIR}/arms"
  GPMPC_OWN_ARM_DIR="${PROJECT_SOURCE_DIR}/docs/own-arm")

gpmpc_add_test(test_urdf_arm LABELS model
  SOURCES test_urdf_arm.cpp
  LIBRARIES gpmpc::setup)
target_compile_definitions(test_urdf_arm PRIVATE ${gpmpc_arm_dirs})

# Debian's kdl_parser ships a catkin package file that pulls in ROS
# packages; the library and its header are all this test needs.
find_library(GPMPC_KDL_LIBRARY orocos-kdl REQUIRED)
find_library(GPMPC_KDL_PARSER_LIBRARY kdl_parser REQUIRED)
find_path(GPMPC_KDL_PARSER_INCLUDE_DIR kdl_parser/kdl_parser.hpp REQUIRED)
gpmpc_add_test(test_dynamics_against_kdl LABELS model
  SOURCES test_dynamics_against_kdl.cpp
  LIBRARIES gpmpc::setup ${GPMPC_KDL_PARSER_LIBRARY} ${GPMPC_KDL_LIBRARY})
target_include_directories(test_dynamics_against_kdl SYSTEM PRIVATE ${GPMPC_KDL_PARSER_INCLUDE_DIR})
target_compile_definitions(test_dynamics_against_kdl PRIVATE ${gpmpc_arm_dirs})

# The walkthrough of docs/own-arm.md over LCM (daemon + sim, both plants).
if(TARGET gpmpc-sim AND TARGET gpmpc-daemon AND TARGET gpmpc-keygen)
  add_test(NAME own_arm_over_lcm
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/own_arm_over_lcm.sh
      $<TARGET_FILE:gpmpc-sim> $<TARGET_FILE:gpmpc-daemon> $<TARGET_FILE:gpmpc-keygen>)
  set_tests_properties(own_arm_over_lcm PROPERTIES LABELS "model;sim;daemon" TIMEOUT 300 RUN_SERIAL TRUE)
endif()
