# gpmpc-sweep end to end, with GNU parallel: one job and two give the same
# summaries (and the Slurm script, collect, a refused value); a sweep
# killed half-way resumes without redoing finished runs; a failing run is
# reported and the others complete; a LASA sweep's batch table is the
# serial runner's; runs on a host without the shared folder come back.
if(TARGET gpmpc-sweep AND TARGET gpmpc-experiment)
  foreach(script sweep_jobs_identical sweep_resume sweep_failing_run)
    add_test(NAME ${script} COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/${script}.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
    set_tests_properties(${script} PROPERTIES LABELS "sweep" TIMEOUT 180)
  endforeach()
  # Timing the runs of two jobs against each other: alone on the machine.
  set_tests_properties(sweep_jobs_identical sweep_resume PROPERTIES RUN_SERIAL TRUE)
  # A LASA sweep regrouped by collect equals the serial batch runner
  # (skipped without the dataset).
  add_test(NAME sweep_lasa_batch
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sweep_lasa_batch.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY}
            ${PROJECT_SOURCE_DIR}/../shared/data/lasa/mat)
  set_tests_properties(sweep_lasa_batch PROPERTIES LABELS "sweep;lasa" TIMEOUT 900 SKIP_RETURN_CODE 77)
  # A sweep over a skill of one's own (base "demonstrations"): runs
  # without a subcommand, its files anchored at the base's folder.
  add_test(NAME sweep_own_skill COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sweep_own_skill.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(sweep_own_skill PROPERTIES LABELS "sweep;lasa" TIMEOUT 180)
  # Across machines: an sshd of the test's own whose host does not share
  # the sweep's folder (skipped without root, openssh-server or rsync).
  add_test(NAME sweep_over_ssh COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/sweep_over_ssh.sh ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(sweep_over_ssh PROPERTIES LABELS "sweep" TIMEOUT 180 SKIP_RETURN_CODE 77)
endif()
