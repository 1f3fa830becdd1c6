# gpmpc::setup — what runs only at start-up and may read files, allocate
# and throw: the configuration (read, written, warned about), the
# catalogue of built-in skills, the demonstration readers and the skill
# learned from them, the bus key's file. Depends on core (and on lcmtypes'
# protocol constants and message authentication).
pkg_check_modules(TOMLPP REQUIRED IMPORTED_TARGET tomlplusplus)
pkg_check_modules(MATIO REQUIRED IMPORTED_TARGET matio)
pkg_check_modules(URDFDOM REQUIRED IMPORTED_TARGET urdfdom)  # the arm files' reader (urdf_arm.hpp)
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)  # the skill files' checksum (skill_file.hpp)
find_package(ZLIB REQUIRED)

gpmpc_add_component(setup
  FUZZ_GUIDED ALL
  SOURCES
    ${CMAKE_CURRENT_SOURCE_DIR}/src/config_reader.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/config_warnings.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/config_writer.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/csv_reader.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/demo_csv_file.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/demo_segmenter.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/lasa_mat_reader.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/message_key.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/realtime.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/skill_catalogue.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/skill_file.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/skill_from_demonstrations.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/stop_signals.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/sweep_reader.cpp
    ${CMAKE_CURRENT_SOURCE_DIR}/src/urdf_arm.cpp
  COMPONENTS core
  PUBLIC gpmpc::lcmtypes gpmpc::message_auth  # protocol.hpp: the default channel names; the bus key
  PRIVATE PkgConfig::TOMLPP PkgConfig::MATIO PkgConfig::SODIUM PkgConfig::URDFDOM PkgConfig::XXHASH
  DEFINITIONS GPMPC_DEFAULT_LASA_DIR="${PROJECT_SOURCE_DIR}/../shared/data/lasa/mat")

# The reader of recorded QP sequences (.qpseq), for the QP benchmark and
# tests; Eigen only, so one build serves both cores.
add_library(gpmpc_qpseq STATIC ${CMAKE_CURRENT_SOURCE_DIR}/src/qpseq_reader.cpp)
target_include_directories(gpmpc_qpseq PUBLIC $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>)
target_link_libraries(gpmpc_qpseq PUBLIC Eigen3::Eigen PRIVATE ZLIB::ZLIB)
gpmpc_set_warnings(gpmpc_qpseq)
add_library(gpmpc::qpseq ALIAS gpmpc_qpseq)
