# gpmpc::core — the controller's mathematics, with no I/O: the Gaussian
# process over time (gp/), arm models (model/), condensed MPC (mpc/), the
# active-set QP solver (qp/) and skills as data with their run-time
# controller (skill/). Each room keeps its sources in src/<room>/.
file(GLOB gpmpc_core_sources CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*/*.cpp)

# The controller shapes to compile, "joints:outputs:N" each: GpMpc is sized
# at compile time, so a configuration can only ask for a listed shape
# (config/README.md, "Controller shapes"). Each shape is one translation
# unit; a 2-joint shape also builds the planar arm's closed form.
set(gpmpc_default_controller_shapes "2:2:20;2:2:45;2:2:90;4:3:20;4:3:45;4:3:90;4:4:45;3:3:20")
set(GPMPC_CONTROLLER_SHAPES "${gpmpc_default_controller_shapes}"
    CACHE STRING "controller shapes to compile, joints:outputs:N separated by ';' (joints 2 to 7)")
set(gpmpc_generated_dir ${CMAKE_CURRENT_BINARY_DIR}/generated)
set(GPMPC_SHAPE_DECLARATIONS "")
set(GPMPC_SHAPE_ENTRIES "")
set(gpmpc_seen_shapes "")
if(GPMPC_CONTROLLER_SHAPES STREQUAL "")
  message(FATAL_ERROR "GPMPC_CONTROLLER_SHAPES is empty: list at least one joints:outputs:N shape")
endif()
foreach(shape IN LISTS GPMPC_CONTROLLER_SHAPES)
  if(NOT shape MATCHES "^([2-7]):([1-9][0-9]?):([1-9][0-9]?[0-9]?)$")
    message(FATAL_ERROR "GPMPC_CONTROLLER_SHAPES: '${shape}' is not joints:outputs:N "
                        "(joints 2 to 7, outputs 1 to 99, N 1 to 999), e.g. 3:3:20")
  endif()
  set(GPMPC_SHAPE_JOINTS ${CMAKE_MATCH_1})
  set(GPMPC_SHAPE_OUTPUTS ${CMAKE_MATCH_2})
  set(GPMPC_SHAPE_HORIZON ${CMAKE_MATCH_3})
  set(GPMPC_SHAPE_NAME "${GPMPC_SHAPE_JOINTS}_${GPMPC_SHAPE_OUTPUTS}_${GPMPC_SHAPE_HORIZON}")
  if(GPMPC_SHAPE_NAME IN_LIST gpmpc_seen_shapes)
    message(FATAL_ERROR "GPMPC_CONTROLLER_SHAPES lists '${shape}' twice")
  endif()
  list(APPEND gpmpc_seen_shapes ${GPMPC_SHAPE_NAME})
  configure_file(src/skill/controller_shape.cpp.in ${gpmpc_generated_dir}/controller_shape_${GPMPC_SHAPE_NAME}.cpp
                 @ONLY)
  list(APPEND gpmpc_core_sources ${gpmpc_generated_dir}/controller_shape_${GPMPC_SHAPE_NAME}.cpp)
  string(APPEND GPMPC_SHAPE_DECLARATIONS
         "std::unique_ptr<SkillController> make_controller_${GPMPC_SHAPE_NAME}(const SkillSpec& spec, "
         "std::vector<HorizonScheduleData>* restored);\n")
  string(APPEND GPMPC_SHAPE_ENTRIES
         "      {{${GPMPC_SHAPE_JOINTS}, ${GPMPC_SHAPE_OUTPUTS}, ${GPMPC_SHAPE_HORIZON}}, &make_controller_${GPMPC_SHAPE_NAME}},\n")
endforeach()
configure_file(src/skill/controller_shapes.cpp.in ${gpmpc_generated_dir}/controller_shapes.cpp @ONLY)
list(APPEND gpmpc_core_sources ${gpmpc_generated_dir}/controller_shapes.cpp)
message(STATUS "gpmpc controller shapes (joints:outputs:N): ${GPMPC_CONTROLLER_SHAPES}")

gpmpc_add_component(core
  SOURCES ${gpmpc_core_sources}
  # What validates skills, worlds and arm parameters read from outside; not
  # the GP, the QP, the controller or the dynamics.
  FUZZ_GUIDED src/skill/world.cpp src/skill/skill_controller.cpp src/skill/paper_skills.cpp
              src/model/model_error.cpp src/model/serial_arm_parameters.cpp src/model/wam4_parameters.cpp
              src/model/joint_chain.cpp
  PUBLIC Eigen3::Eigen)
# The generated shapes include the controller's private header.
target_include_directories(gpmpc_core PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/src/skill)
