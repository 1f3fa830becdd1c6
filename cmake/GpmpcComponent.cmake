# gpmpc_add_component(<name> SOURCES <file>...
#     [COMPONENTS <component>...] [PRIVATE_COMPONENTS <component>...]
#     [PUBLIC <target>...] [PRIVATE <target>...] [DEFINITIONS <definition>...]
#     [FUZZ_GUIDED ALL | FUZZ_GUIDED <file>...])
#
# One component of the project as a static library gpmpc::<name>, with its
# headers in <folder>/include. COMPONENTS are other components (short
# names: core, setup, sim, ...) linked publicly, PRIVATE_COMPONENTS
# privately; PUBLIC and PRIVATE are any other targets. The programs and the
# tests link the same library: a build checked for allocations and
# assertions is a whole tree of its own (GPMPC_CHECKED_BUILD).
# FUZZ_GUIDED names the sources that read outside input or validate it
# (ALL: every source): in the fuzz build (GPMPC_FUZZ) they carry libFuzzer's
# coverage guidance (cmake/GpmpcSanitizers.cmake), the rest does not.
function(gpmpc_add_component name)
  cmake_parse_arguments(arg "" "" "SOURCES;COMPONENTS;PRIVATE_COMPONENTS;PUBLIC;PRIVATE;DEFINITIONS;FUZZ_GUIDED"
    ${ARGN})
  set(target gpmpc_${name})
  add_library(${target} STATIC ${arg_SOURCES})
  target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
  set(public_links ${arg_PUBLIC})
  foreach(component IN LISTS arg_COMPONENTS)
    list(APPEND public_links gpmpc::${component})
  endforeach()
  set(private_links ${arg_PRIVATE})
  foreach(component IN LISTS arg_PRIVATE_COMPONENTS)
    list(APPEND private_links gpmpc::${component})
  endforeach()
  target_link_libraries(${target} PUBLIC ${public_links} PRIVATE ${private_links})
  if(arg_DEFINITIONS)
    target_compile_definitions(${target} PRIVATE ${arg_DEFINITIONS})
  endif()
  if(GPMPC_FUZZ AND arg_FUZZ_GUIDED STREQUAL "ALL")
    target_compile_options(${target} PRIVATE ${GPMPC_FUZZ_GUIDANCE})
  elseif(GPMPC_FUZZ AND arg_FUZZ_GUIDED)
    set_source_files_properties(${arg_FUZZ_GUIDED} PROPERTIES COMPILE_OPTIONS "${GPMPC_FUZZ_GUIDANCE}")
  endif()
  gpmpc_set_warnings(${target})
  add_library(gpmpc::${name} ALIAS ${target})
endfunction()
