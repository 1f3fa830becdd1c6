# gpmpc-record (tools/record): its segmentation and CSV file (setup/), and
# the program recording daemon + simulator runs over LCM.
gpmpc_add_test(test_demo_segmenter LABELS record
  SOURCES test_demo_segmenter.cpp
  LIBRARIES gpmpc::setup)

# Three lock-step daemon + simulator runs recorded into one file, checked
# against the simulator's own logs, then a skill trained from it.
if(TARGET gpmpc-record AND TARGET gpmpc-sim AND TARGET gpmpc-daemon AND TARGET gpmpc-keygen)
  add_test(NAME record_sim_runs
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/record_sim_runs.sh
      $<TARGET_FILE:gpmpc-record> $<TARGET_FILE:gpmpc-sim> $<TARGET_FILE:gpmpc-daemon> $<TARGET_FILE:gpmpc-keygen>)
  set_tests_properties(record_sim_runs PROPERTIES LABELS "record;sim;daemon" TIMEOUT 120 RUN_SERIAL TRUE)
endif()
