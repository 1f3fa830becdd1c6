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
