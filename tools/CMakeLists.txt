# What users run around the system: command-line programs (the demo,
# benchmarks, experiment runners, fault injection) and plot scripts. Each
# tool has its own folder; nothing else includes them.
foreach(tool demo bench qpbench experiment fault sweep keygen skill record lcm-echo fit tune)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${tool}/CMakeLists.txt)
    add_subdirectory(${tool})
  endif()
endforeach()
