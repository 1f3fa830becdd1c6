# gpmpc_add_component(<name> SOURCES <file>...
#     [COMPONENTS <component>...] [PRIVATE_COMPONENTS <component>...]
#     [PUBLIC <target>...] [PRIVATE <target>...] [DEFINITIONS <definition>...]
#     [CHECKED_DEFINITIONS <definition>...] [CHECKED_OPTIONS <option>...])
#
# One component of the project as a static library gpmpc::<name>, with its
# headers in <folder>/include. COMPONENTS are other components (short
# names: core, setup, sim, ...) linked publicly, PRIVATE_COMPONENTS
# privately; PUBLIC and PRIVATE are any other targets.
#
# With GPMPC_CHECKED_TWINS (tests on, GPMPC_CHECK_NO_MALLOC on), each
# component also has a checked twin, gpmpc::<name>_checked, built on the
# checked twins of its components, down to a core compiled with Eigen's
# runtime allocation check and assertions (CHECKED_DEFINITIONS and
# CHECKED_OPTIONS, public): inline Eigen code must agree in every
# translation unit of a binary, so a test binary links twins only.
# gpmpc::<name>_tested is the build the tests link: the twin where there is
# one, else the component itself.
function(gpmpc_add_component name)
  cmake_parse_arguments(arg "" ""
    "SOURCES;COMPONENTS;PRIVATE_COMPONENTS;PUBLIC;PRIVATE;DEFINITIONS;CHECKED_DEFINITIONS;CHECKED_OPTIONS" ${ARGN})
  set(suffixes "_plain")
  if(GPMPC_CHECKED_TWINS)
    list(APPEND suffixes "_checked")
  endif()
  foreach(suffix IN LISTS suffixes)
    string(REPLACE "_plain" "" suffix "${suffix}")
    set(target gpmpc_${name}${suffix})
    add_library(${target} STATIC ${arg_SOURCES})
    target_include_directories(${target} PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
    set(public_links ${arg_PUBLIC})
    foreach(component IN LISTS arg_COMPONENTS)
      list(APPEND public_links gpmpc::${component}${suffix})
    endforeach()
    set(private_links ${arg_PRIVATE})
    foreach(component IN LISTS arg_PRIVATE_COMPONENTS)
      list(APPEND private_links gpmpc::${component}${suffix})
    endforeach()
    target_link_libraries(${target} PUBLIC ${public_links} PRIVATE ${private_links})
    if(arg_DEFINITIONS)
      target_compile_definitions(${target} PRIVATE ${arg_DEFINITIONS})
    endif()
    if(suffix STREQUAL "_checked")
      if(arg_CHECKED_DEFINITIONS)
        target_compile_definitions(${target} PUBLIC ${arg_CHECKED_DEFINITIONS})
      endif()
      if(arg_CHECKED_OPTIONS)
        target_compile_options(${target} PUBLIC ${arg_CHECKED_OPTIONS})
      endif()
    endif()
    gpmpc_set_warnings(${target})
    add_library(gpmpc::${name}${suffix} ALIAS ${target})
  endforeach()
  if(GPMPC_CHECKED_TWINS)
    add_library(gpmpc::${name}_tested ALIAS gpmpc_${name}_checked)
  else()
    add_library(gpmpc::${name}_tested ALIAS gpmpc_${name})
  endif()
endfunction()
