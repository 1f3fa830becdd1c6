# Benchmarks: they report timings as JSON; tests never assert time.
find_package(nlohmann_json 3 REQUIRED)

add_executable(gpmpc-bench-gp bench_gp.cpp)
target_link_libraries(gpmpc-bench-gp PRIVATE gpmpc::core nlohmann_json::nlohmann_json)
gpmpc_set_warnings(gpmpc-bench-gp)

# The first solves of fresh solver objects in a new process (page faults, first runs).
add_executable(gpmpc-bench-first-solve bench_first_solve.cpp)
target_link_libraries(gpmpc-bench-first-solve PRIVATE gpmpc::core nlohmann_json::nlohmann_json)
gpmpc_set_warnings(gpmpc-bench-first-solve)

# The full control step in closed loop (the experiment runner's loop).
find_package(CLI11 REQUIRED)
add_executable(gpmpc-bench-step bench_step.cpp)
target_link_libraries(gpmpc-bench-step PRIVATE gpmpc::experiment CLI11::CLI11 nlohmann_json::nlohmann_json)
gpmpc_set_warnings(gpmpc-bench-step)

# The real system's timing: gpmpc-sim and gpmpc-daemon in real time inside
# tools/lcm-netns, observed over LCM (wake-up lateness, compute, latency).
add_executable(gpmpc-bench-loop bench_loop.cpp)
target_link_libraries(gpmpc-bench-loop PRIVATE gpmpc::lcmtypes gpmpc::setup CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(gpmpc-bench-loop PRIVATE GPMPC_LCM_NETNS="${PROJECT_SOURCE_DIR}/tools/lcm-netns")
gpmpc_set_warnings(gpmpc-bench-loop)
gpmpc_lcm_subscriber(gpmpc-bench-loop)
add_dependencies(gpmpc-bench-loop gpmpc-sim gpmpc-daemon)
