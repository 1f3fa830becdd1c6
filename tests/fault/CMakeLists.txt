# Fault injection (tools/fault/fault-scenarios): gpmpc-daemon and gpmpc-sim
# in real time over LCM inside a private network namespace, one fault each —
# the simulator or the daemon killed and restarted, 10 % message loss with
# 0–4 ms delay, a burst of garbage on both channels, CPU contention. Each
# checks the safety bar (clean exits, every commanded torque within limits,
# holds in time, the skill going on) and writes its report under
# <build>/fault/. Real time: run one at a time.
if(TARGET gpmpc-sim AND TARGET gpmpc-daemon AND TARGET gpmpc-experiment AND TARGET gpmpc-fault-inject)
  foreach(scenario baseline sim-restart daemon-restart loss-delay garbage cpu-contention)
    add_test(NAME fault_${scenario}
      COMMAND ${PROJECT_SOURCE_DIR}/tools/fault/fault-scenarios ${scenario}
              --out ${PROJECT_BINARY_DIR}/fault --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
    set_tests_properties(fault_${scenario} PROPERTIES LABELS fault TIMEOUT 120 RUN_SERIAL TRUE)
  endforeach()
endif()

# A soak of GPMPC_SOAK_MINUTES (tools/soak/soak): a skill repeated in real
# time; no process dies, both end cleanly, no RSS growth beyond 1 MiB after
# warm-up; deadline misses, compute drift and holds are reported
# (soak.json), not judged: on this kind of machine they measure the
# machine. The default run of tools/soak/soak is 30 min. The sanitizer job
# (tools/ci/sanitizers.sh) soaks half a minute: the sanitizers report a
# leak or a bad access the first time it happens, and under ASan's
# quarantine the RSS bound measures the allocator, not the program.
# Not RUN_SERIAL: nothing it judges depends on timing, and its two processes
# at 100 Hz leave the other core to the suite. The highest COST starts it
# first, so that the suite's CPU-bound tests run beside it; the real-time
# tests (RUN_SERIAL) still run alone, after it.
set(GPMPC_SOAK_MINUTES 2 CACHE STRING "Length of the soak test, minutes (0.1 to 1440)")
if(TARGET gpmpc-sim AND TARGET gpmpc-daemon)
  add_test(NAME soak
    COMMAND ${PROJECT_SOURCE_DIR}/tools/soak/soak --minutes ${GPMPC_SOAK_MINUTES}
            --out ${PROJECT_BINARY_DIR}/soak --bin ${CMAKE_RUNTIME_OUTPUT_DIRECTORY})
  set_tests_properties(soak PROPERTIES LABELS fault TIMEOUT 300 COST 1000)
endif()
