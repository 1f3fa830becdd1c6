# The walkthroughs of docs/, run as written: every command of
# docs/own-skill.md (train, skill file, load over LCM, run, record,
# retrain) inside a private network namespace.
if(TARGET gpmpc-sim AND TARGET gpmpc-daemon AND TARGET gpmpc-skill AND TARGET gpmpc-record AND TARGET gpmpc-lcm-echo)
  add_test(NAME own_skill_walkthrough
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/own_skill_walkthrough.sh ${PROJECT_BINARY_DIR})
  set_tests_properties(own_skill_walkthrough PROPERTIES LABELS "skill;daemon;sim;lasa" TIMEOUT 480 RUN_SERIAL TRUE)
endif()
