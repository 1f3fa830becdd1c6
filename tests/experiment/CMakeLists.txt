# The experiment runner's library: metrics on synthetic record tables, the
# CSV round trip, the LCM log reader, the paper's planar experiments in
# closed loop and its command delay, summaries of a configuration's run, and the printed
# configuration's round trip through a closed loop.
gpmpc_add_test(test_experiment LABELS mpc SOURCES
  test_metrics.cpp
  test_closed_loop.cpp
  test_command_delay.cpp
  test_lcm_log_records.cpp
  test_summary_fidelity.cpp
  test_config_round_trip.cpp
  test_adaptive_runs.cpp
  LIBRARIES gpmpc::experiment gpmpc::lcmtypes)
target_compile_definitions(test_experiment PRIVATE GPMPC_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  GPMPC_TEST_EXPERIMENT_DIR="${CMAKE_CURRENT_SOURCE_DIR}")

# The choice of the torque weight and the velocity multiplier
# (experiment/weight_tuning.hpp): the search's logic on synthetic closed
# loops (pass/fail and mean |tau| per weight), the criteria and the rule on synthetic data, one small search on
# planar-joint in closed loop.
gpmpc_add_test(test_weight_tuning LABELS mpc lasa SOURCES
  test_weight_tuning.cpp
  LIBRARIES gpmpc::experiment gpmpc::setup)

# The same skill through gpmpc-sim + gpmpc-daemon over LCM (tools/run-over-lcm,
# inside a private network namespace): lock-step equal to 1e-9, real time
# within a tolerance (skipped, never passed, after timing faults).
if(TARGET gpmpc-sim AND TARGET gpmpc-daemon AND TARGET gpmpc-experiment)
  add_test(NAME lcm_run_matches_in_process
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lcm_run_matches_in_process.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(lcm_run_matches_in_process PROPERTIES LABELS "daemon;sim" TIMEOUT 300 RUN_SERIAL TRUE
    SKIP_RETURN_CODE 77)
endif()

# A configuration of one's own, in process and through gpmpc-sim +
# gpmpc-daemon over LCM (lock-step): both summaries report its name,
# controller settings and limits, and agree to 1e-9.
if(TARGET gpmpc-sim AND TARGET gpmpc-daemon AND TARGET gpmpc-experiment)
  add_test(NAME summary_of_own_config
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/summary_of_own_config.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(summary_of_own_config PROPERTIES LABELS "mpc;daemon;sim" TIMEOUT 300 RUN_SERIAL TRUE)
endif()

# The skills of one's own in process without a subcommand (gpmpc-experiment
# --config): the demonstrations examples (joint and task space) and the
# three-link arm's waypoints; their summaries' keys and tracking bounds.
if(TARGET gpmpc-experiment)
  add_test(NAME own_skills_in_process
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/own_skills_in_process.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(own_skills_in_process PROPERTIES LABELS "lasa;sim" TIMEOUT 300)
endif()
