# Attacks from the bus (label security), inside tools/lcm-netns: forged and
# blind messages with the bus key on, and a second controller on a leased
# arm. RUN_SERIAL: daemon, simulator and attacker share the cores.
if(TARGET gpmpc-sim AND TARGET gpmpc-daemon AND TARGET gpmpc-fault-inject AND TARGET gpmpc-keygen)
  add_test(NAME security_attacks_over_lcm
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/attacks_over_lcm.sh
      $<TARGET_FILE:gpmpc-sim> $<TARGET_FILE:gpmpc-daemon> $<TARGET_FILE:gpmpc-fault-inject>
      $<TARGET_FILE:gpmpc-keygen>)
  set_tests_properties(security_attacks_over_lcm PROPERTIES LABELS "security;daemon;sim" TIMEOUT 400 RUN_SERIAL TRUE)
endif()

# The in-process cases tagged [security] of the daemon's and the
# simulator's tests, again under this label, so that `ctest -L security`
# runs every check of authentication, sessions, the lease and the envelope.
foreach(program test_control_loop test_sim_process)
  if(TARGET ${program})
    add_test(NAME security_${program}_cases COMMAND $<TARGET_FILE:${program}> "[security]" --warn NoTests)
    set_tests_properties(security_${program}_cases PROPERTIES LABELS security)
  endif()
endforeach()
