# gpmpc::lcmtypes — LCM message definitions (arm state, torque command,
# controller status), generated at build time for C++ (an INTERFACE target
# exporting the headers) and, with GPMPC_BUILD_JAVA_TYPES, for Java (a jar
# that lcm-spy loads to decode every channel). See README.md.
#
# Bookworm's LCM 1.3.1 ships no CMake package (no lcm_wrap_types), hence
# pkg-config and an explicit lcm-gen command.
pkg_check_modules(LCM REQUIRED IMPORTED_TARGET lcm)
find_program(LCM_GEN lcm-gen REQUIRED)

# Every type, listed by hand: the generated file names are derived from this
# list, so a .lcm file missing here is simply not built (and its fingerprint
# test cannot exist), rather than picked up by accident.
set(gpmpc_lcm_type_names
  arm_state_t
  arm_command_t
  controller_status_t
  skill_command_t)

set(gpmpc_lcm_files "")
set(gpmpc_lcm_hpp_files "")
set(gpmpc_lcm_java_files "")
set(gpmpc_lcm_cpp_dir ${CMAKE_CURRENT_BINARY_DIR}/cpp)
set(gpmpc_lcm_java_dir ${CMAKE_CURRENT_BINARY_DIR}/java)
foreach(type ${gpmpc_lcm_type_names})
  list(APPEND gpmpc_lcm_files ${CMAKE_CURRENT_SOURCE_DIR}/${type}.lcm)
  list(APPEND gpmpc_lcm_hpp_files ${gpmpc_lcm_cpp_dir}/gpmpc/${type}.hpp)
  list(APPEND gpmpc_lcm_java_files ${gpmpc_lcm_java_dir}/gpmpc/${type}.java)
endforeach()

# Fail at configure time, not in the middle of a build, if the list and the
# folder disagree.
file(GLOB gpmpc_lcm_files_on_disk ${CMAKE_CURRENT_SOURCE_DIR}/*.lcm)
list(SORT gpmpc_lcm_files_on_disk)
set(gpmpc_lcm_files_sorted ${gpmpc_lcm_files})
list(SORT gpmpc_lcm_files_sorted)
if(NOT gpmpc_lcm_files_on_disk STREQUAL gpmpc_lcm_files_sorted)
  message(FATAL_ERROR
    "lcmtypes: the .lcm files on disk (${gpmpc_lcm_files_on_disk}) differ "
    "from gpmpc_lcm_type_names in lcmtypes/CMakeLists.txt")
endif()

# C++: headers only, under <build>/lcmtypes/cpp/gpmpc/<type>.hpp, included as
# <gpmpc/<type>.hpp>.
add_custom_command(
  OUTPUT ${gpmpc_lcm_hpp_files}
  COMMAND ${LCM_GEN} --cpp --cpp-std c++11 --cpp-hpath ${gpmpc_lcm_cpp_dir}
          ${gpmpc_lcm_files}
  DEPENDS ${gpmpc_lcm_files}
  COMMENT "lcm-gen: C++ headers for ${gpmpc_lcm_type_names}"
  VERBATIM)
add_custom_target(gpmpc_lcmtypes_cpp DEPENDS ${gpmpc_lcm_hpp_files})

add_library(gpmpc_lcmtypes INTERFACE)
add_library(gpmpc::lcmtypes ALIAS gpmpc_lcmtypes)
add_dependencies(gpmpc_lcmtypes gpmpc_lcmtypes_cpp)
# The generated headers compile clean under -Wall -Wextra -Wpedantic (the
# test target includes them with those flags), so they are ordinary includes.
# Beside them, include/gpmpc/lcm/protocol.hpp: the arrays' capacity and the
# default channel names.
target_include_directories(gpmpc_lcmtypes INTERFACE ${gpmpc_lcm_cpp_dir} ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gpmpc_lcmtypes INTERFACE PkgConfig::LCM)
target_compile_features(gpmpc_lcmtypes INTERFACE cxx_std_11)

# For tests and tools elsewhere in the tree.
set(GPMPC_LCM_TYPE_NAMES ${gpmpc_lcm_type_names} PARENT_SCOPE)

# Java: the same types in a jar for lcm-spy, plus a launcher with its class
# path baked in (build/bin/gpmpc-lcm-spy, which runs tools/lcm-spy).
option(GPMPC_BUILD_JAVA_TYPES "Build the LCM types jar for lcm-spy" ON)
if(GPMPC_BUILD_JAVA_TYPES)
  find_package(Java 1.8 REQUIRED COMPONENTS Development)
  include(UseJava)
  pkg_get_variable(LCM_JAVA_CLASSPATH lcm-java classpath)
  if(NOT LCM_JAVA_CLASSPATH OR NOT EXISTS "${LCM_JAVA_CLASSPATH}")
    message(FATAL_ERROR
      "lcmtypes: lcm.jar not found (pkg-config --variable=classpath lcm-java); "
      "install liblcm-java or set -DGPMPC_BUILD_JAVA_TYPES=OFF")
  endif()
  find_file(JCHART2D_JAR jchart2d.jar PATHS /usr/share/java NO_DEFAULT_PATH
    DOC "jchart2d.jar (Debian libjchart2d-java), needed by lcm-spy's plots")

  add_custom_command(
    OUTPUT ${gpmpc_lcm_java_files}
    COMMAND ${LCM_GEN} --java --jpath ${gpmpc_lcm_java_dir} ${gpmpc_lcm_files}
    DEPENDS ${gpmpc_lcm_files}
    COMMENT "lcm-gen: Java sources for ${gpmpc_lcm_type_names}"
    VERBATIM)

  set(CMAKE_JAVA_COMPILE_FLAGS -encoding UTF-8 -Xlint:-options)
  add_jar(gpmpc_lcmtypes_jar
    SOURCES ${gpmpc_lcm_java_files}
    INCLUDE_JARS ${LCM_JAVA_CLASSPATH}
    OUTPUT_NAME gpmpc_lcmtypes)
  get_target_property(GPMPC_LCMTYPES_JAR gpmpc_lcmtypes_jar JAR_FILE)

  if(JCHART2D_JAR)
    set(gpmpc_jchart2d_jar ${JCHART2D_JAR})
  else()
    message(WARNING "lcmtypes: jchart2d.jar not found (libjchart2d-java); "
      "gpmpc-lcm-spy will not start until it is installed")
    set(gpmpc_jchart2d_jar /usr/share/java/jchart2d.jar)
  endif()
  set(GPMPC_LCMTYPES_JAR ${GPMPC_LCMTYPES_JAR} PARENT_SCOPE)
  set(GPMPC_LCM_SPY ${PROJECT_BINARY_DIR}/bin/gpmpc-lcm-spy PARENT_SCOPE)
  configure_file(gpmpc-lcm-spy.in ${PROJECT_BINARY_DIR}/bin/gpmpc-lcm-spy
    @ONLY FILE_PERMISSIONS
      OWNER_READ OWNER_WRITE OWNER_EXECUTE GROUP_READ GROUP_EXECUTE
      WORLD_READ WORLD_EXECUTE)
endif()

# Message authentication (include/gpmpc/lcm/message_auth.hpp): the MAC at
# the end of every type, under the bus key, with libsodium.
pkg_check_modules(SODIUM REQUIRED IMPORTED_TARGET GLOBAL libsodium)
add_library(gpmpc_message_auth src/message_auth.cpp)
add_library(gpmpc::message_auth ALIAS gpmpc_message_auth)
target_include_directories(gpmpc_message_auth PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
target_link_libraries(gpmpc_message_auth PRIVATE PkgConfig::SODIUM)
target_compile_features(gpmpc_message_auth PUBLIC cxx_std_17)
gpmpc_set_warnings(gpmpc_message_auth)
