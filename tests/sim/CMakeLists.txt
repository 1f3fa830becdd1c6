find_package(nlohmann_json 3 REQUIRED)  # the loader test edits copies of wam4.json

gpmpc_add_test(test_sim LABELS sim SOURCES
  test_arm_integrator.cpp
  test_wam4_parameters_io.cpp
  LIBRARIES gpmpc::sim nlohmann_json::nlohmann_json)

# The simulator process's logic in process (injected publisher and clock).
gpmpc_add_test(test_sim_process LABELS sim SOURCES
  test_sim_process.cpp
  LIBRARIES gpmpc::sim)

# gpmpc-sim as a process over UDP multicast (inside tools/lcm-netns), with a
# scripted responder in place of the daemon: lockstep determinism, the
# watchdog hold, --max-wait, clean exit on signals. RUN_SERIAL: its realtime
# part needs the responder's answers within 3 periods of their states, which
# a parallel test's load can delay.
if(TARGET gpmpc-sim)
  add_executable(sim_command_responder sim_command_responder.cpp)
  target_link_libraries(sim_command_responder PRIVATE gpmpc::lcmtypes)
  set_target_properties(sim_command_responder PROPERTIES
    RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  gpmpc_set_warnings(sim_command_responder)
  add_test(NAME sim_process_over_lcm
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim_process_check.sh
      $<TARGET_FILE:gpmpc-sim> $<TARGET_FILE:sim_command_responder>)
  set_tests_properties(sim_process_over_lcm PROPERTIES LABELS sim TIMEOUT 180 RUN_SERIAL TRUE)
endif()

# gpmpc-sim with the real gpmpc-daemon (inside tools/lcm-netns): lockstep
# closed loop, deterministic; stopping the daemon engages the sim's hold.
# The daemon's statuses (daemon_status_probe, tests/daemon) tell when it
# runs. RUN_SERIAL: in real time, daemon and sim share the cores.
if(TARGET gpmpc-sim AND TARGET gpmpc-daemon)
  add_test(NAME sim_daemon_closed_loop
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim_daemon_closed_loop.sh
      $<TARGET_FILE:gpmpc-sim> $<TARGET_FILE:gpmpc-daemon> $<TARGET_FILE:daemon_status_probe>)
  set_tests_properties(sim_daemon_closed_loop PROPERTIES LABELS sim TIMEOUT 300 RUN_SERIAL TRUE)
  # The same against the ODE plant (gpmpc-sim --engine ode).
  add_test(NAME sim_daemon_closed_loop_ode
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sim_daemon_closed_loop.sh
      $<TARGET_FILE:gpmpc-sim> $<TARGET_FILE:gpmpc-daemon> $<TARGET_FILE:daemon_status_probe> ode)
  set_tests_properties(sim_daemon_closed_loop_ode PROPERTIES LABELS sim TIMEOUT 300 RUN_SERIAL TRUE)
endif()

# The ODE plant against the RK4 plant, its stops, hold and refusals; with
# the C heap counted too (ODE allocates with malloc).
gpmpc_add_test(test_ode_arm LABELS sim SOURCES
  test_ode_arm.cpp
  ${PROJECT_SOURCE_DIR}/tests/support/c_heap_counter.cpp
  LIBRARIES gpmpc::sim)
