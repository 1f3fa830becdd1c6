# Tests of the LCM message types (labels daemon, as the types belong to the
# daemon's component, and lcm). Fingerprints are pinned in pinned_fingerprints.txt,
# shared by the C++ and the Java checks.
set(gpmpc_lcm_pins ${CMAKE_CURRENT_SOURCE_DIR}/pinned_fingerprints.txt)

gpmpc_add_test(test_lcmtypes LABELS daemon lcm
  SOURCES test_lcmtypes.cpp
  LIBRARIES gpmpc::lcmtypes)
target_compile_definitions(test_lcmtypes PRIVATE
  GPMPC_LCM_PINNED_FINGERPRINTS="${gpmpc_lcm_pins}")
gpmpc_lcm_subscriber(test_lcmtypes)

if(GPMPC_BUILD_JAVA_TYPES)
  add_test(NAME lcm_types_jar
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/check_types_jar.sh
      ${GPMPC_LCM_SPY} ${GPMPC_LCMTYPES_JAR} ${gpmpc_lcm_pins}
      ${CMAKE_CURRENT_SOURCE_DIR}/CheckSpyTypes.java $<TARGET_FILE:lcm_log_probe>)
  set_tests_properties(lcm_types_jar PROPERTIES LABELS "daemon;lcm")
endif()

# An lcm-logger log of the types decodes with the generated C++ (over UDP
# multicast, so the script runs itself inside tools/lcm-netns).
add_executable(lcm_log_probe lcm_log_probe.cpp)
target_link_libraries(lcm_log_probe PRIVATE gpmpc::lcmtypes)
set_target_properties(lcm_log_probe PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
gpmpc_set_warnings(lcm_log_probe)
add_test(NAME lcm_logger_log_decodes
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/log_roundtrip.sh $<TARGET_FILE:lcm_log_probe>)
set_tests_properties(lcm_logger_log_decodes PROPERTIES LABELS "daemon;lcm" TIMEOUT 60)

# Message authentication and the bus key's file.
gpmpc_add_test(test_message_auth LABELS daemon security
  SOURCES test_message_auth.cpp
  LIBRARIES gpmpc::lcmtypes gpmpc::message_auth gpmpc::setup)

# gpmpc-lcm-echo: on logs written with lcm::LogFile (lcm_echo_fixture) in
# text, JSON and CSV modes, field by field (check_lcm_echo.py); live inside
# tools/lcm-netns with --count; and gpmpc-lcm-spy without a display.
if(TARGET gpmpc-lcm-echo)
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  add_executable(lcm_echo_fixture lcm_echo_fixture.cpp)
  target_link_libraries(lcm_echo_fixture PRIVATE gpmpc::lcmtypes gpmpc::message_auth)
  set_target_properties(lcm_echo_fixture PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/tests)
  gpmpc_set_warnings(lcm_echo_fixture)
  set_property(GLOBAL APPEND PROPERTY GPMPC_TEST_PROGRAMS lcm_echo_fixture)
  add_test(NAME lcm_echo_log
    COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/check_lcm_echo.py log
      $<TARGET_FILE:gpmpc-lcm-echo> $<TARGET_FILE:lcm_echo_fixture>)
  add_test(NAME lcm_echo_live
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lcm_echo_live.sh $<TARGET_FILE:gpmpc-lcm-echo>
      $<TARGET_FILE:lcm_log_probe> ${CMAKE_CURRENT_SOURCE_DIR}/check_lcm_echo.py)
  set_tests_properties(lcm_echo_log lcm_echo_live PROPERTIES LABELS "daemon;lcm;lcm-echo" TIMEOUT 120)
endif()
if(GPMPC_BUILD_JAVA_TYPES)
  add_test(NAME lcm_spy_headless COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lcm_spy_headless.sh ${GPMPC_LCM_SPY})
  set_tests_properties(lcm_spy_headless PROPERTIES LABELS "daemon;lcm;lcm-spy" TIMEOUT 120)
endif()
