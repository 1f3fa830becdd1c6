# Tests of daemon/: the control loop, its parts and its LCM side.
gpmpc_add_test(test_control_loop LABELS daemon
  SOURCES test_control_loop.cpp test_loop_parts.cpp test_lcm_port.cpp test_udpm_receiver.cpp
  LIBRARIES gpmpc::daemon)
gpmpc_lcm_subscriber(test_control_loop)

# Run-time skill control: the skill service's checks, the switch at a step
# boundary and its torque rate limit, the status.
gpmpc_add_test(test_skill_requests LABELS daemon skill
  SOURCES test_skill_requests.cpp
  LIBRARIES gpmpc::daemon)

# Multi-process: daemon and gpmpc-sim over UDP multicast inside tools/lcm-netns.
add_executable(daemon_status_probe status_probe.cpp)
target_link_libraries(daemon_status_probe PRIVATE gpmpc::lcmtypes)
set_target_properties(daemon_status_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
gpmpc_set_warnings(daemon_status_probe)
gpmpc_lcm_subscriber(daemon_status_probe)
if(TARGET gpmpc-sim)
  add_test(NAME daemon_sim_watchdog
    COMMAND ${PROJECT_SOURCE_DIR}/tools/lcm-netns ${CMAKE_CURRENT_SOURCE_DIR}/sim_watchdog.sh
            $<TARGET_FILE:gpmpc-daemon> $<TARGET_FILE:gpmpc-sim> $<TARGET_FILE:daemon_status_probe>)
  set_tests_properties(daemon_sim_watchdog PROPERTIES LABELS daemon TIMEOUT 120)
endif()

# Both programs refuse an invalid configuration file before starting.
if(TARGET gpmpc-sim)
  add_test(NAME daemon_sim_refuse_bad_config
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/refuses_bad_config.sh $<TARGET_FILE:gpmpc-daemon> $<TARGET_FILE:gpmpc-sim>)
  set_tests_properties(daemon_sim_refuse_bad_config PROPERTIES LABELS "daemon;sim" TIMEOUT 120)
endif()

# What the READMEs promise of the command lines, on the processes (inside
# tools/lcm-netns): --print-config loads again as itself, --lcm-url and the
# channel options override [run] (printed, logged and used), --stats-json
# has the documented keys, and an LCM URL that cannot be set up ends either
# program with exit code 1.
if(TARGET gpmpc-sim)
  add_test(NAME daemon_sim_command_line
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/command_line_promises.sh
            $<TARGET_FILE:gpmpc-daemon> $<TARGET_FILE:gpmpc-sim> $<TARGET_FILE:daemon_status_probe>)
  set_tests_properties(daemon_sim_command_line PROPERTIES LABELS "daemon;sim" TIMEOUT 180)
endif()

# The whole cycle on UDP multicast, counted for allocations: a Catch2
# program that CTest runs inside tools/lcm-netns.
add_executable(test_cycle_over_lcm test_cycle_over_lcm.cpp ${PROJECT_SOURCE_DIR}/tests/support/c_heap_counter.cpp)
target_link_libraries(test_cycle_over_lcm PRIVATE gpmpc_test_support gpmpc::daemon Catch2::Catch2WithMain)
set_target_properties(test_cycle_over_lcm PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
gpmpc_set_warnings(test_cycle_over_lcm)
gpmpc_lcm_subscriber(test_cycle_over_lcm)
set_property(GLOBAL APPEND PROPERTY GPMPC_TEST_PROGRAMS test_cycle_over_lcm)
add_test(NAME daemon_cycle_over_lcm
  COMMAND ${PROJECT_SOURCE_DIR}/tools/lcm-netns $<TARGET_FILE:test_cycle_over_lcm> --warn NoTests)
set_tests_properties(daemon_cycle_over_lcm PROPERTIES LABELS daemon TIMEOUT 120
  SKIP_REGULAR_EXPRESSION "GPMPC_TEST_SKIPPED")
