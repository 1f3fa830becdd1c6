# Tests of the LCM message types (label daemon: the types belong to the
# daemon's component). Fingerprints are pinned in pinned_fingerprints.txt,
# shared by the C++ and the Java checks.
set(gpmpc_lcm_pins ${CMAKE_CURRENT_SOURCE_DIR}/pinned_fingerprints.txt)

gpmpc_add_test(test_lcmtypes LABELS daemon
  SOURCES test_lcmtypes.cpp
  LIBRARIES gpmpc::lcmtypes)
target_compile_definitions(test_lcmtypes PRIVATE
  GPMPC_LCM_PINNED_FINGERPRINTS="${gpmpc_lcm_pins}")
gpmpc_lcm_subscriber(test_lcmtypes)

if(GPMPC_BUILD_JAVA_TYPES)
  add_test(NAME lcm_types_jar
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_types_jar.sh
      ${GPMPC_LCM_SPY} ${GPMPC_LCMTYPES_JAR} ${gpmpc_lcm_pins}
      ${CMAKE_CURRENT_SOURCE_DIR}/CheckSpyTypes.java)
  set_tests_properties(lcm_types_jar PROPERTIES LABELS daemon)
endif()

# An lcm-logger log of the types decodes with the generated C++ (over UDP
# multicast, so the script runs itself inside tools/lcm-netns).
add_executable(lcm_log_probe lcm_log_probe.cpp)
target_link_libraries(lcm_log_probe PRIVATE gpmpc::lcmtypes)
set_target_properties(lcm_log_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
gpmpc_set_warnings(lcm_log_probe)
add_test(NAME lcm_logger_log_decodes
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/log_roundtrip.sh $<TARGET_FILE:lcm_log_probe>)
set_tests_properties(lcm_logger_log_decodes PROPERTIES LABELS daemon TIMEOUT 60)

# Message authentication and the bus key's file.
gpmpc_add_test(test_message_auth LABELS daemon security
  SOURCES test_message_auth.cpp
  LIBRARIES gpmpc::lcmtypes gpmpc::message_auth gpmpc::setup)
