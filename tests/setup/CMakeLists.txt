# Tests of setup/: the configuration (read, written, warned about), the
# catalogue of built-in skills and the files of config/. Labelled daemon
# too: the configuration is what the daemon (and the simulator) start from.
gpmpc_add_test(test_config LABELS setup daemon
  SOURCES test_config.cpp test_config_arm.cpp
  LIBRARIES gpmpc::setup)
target_compile_definitions(test_config PRIVATE GPMPC_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config"
  GPMPC_ARMS_DIR="${PROJECT_SOURCE_DIR}/arms" GPMPC_OWN_ARM_DIR="${PROJECT_SOURCE_DIR}/docs/own-arm")

# Sweep files: their expansion into runs and their errors.
gpmpc_add_test(test_sweep LABELS setup sweep
  SOURCES test_sweep.cpp
  LIBRARIES gpmpc::setup)
