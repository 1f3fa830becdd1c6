# gpmpc-record: demonstrations recorded from the arm states on LCM, as the
# project's demonstration CSV (README.md). The segmentation and the file
# writer are start-up code of setup/ (demo_segmenter.hpp, demo_csv_file.hpp),
# so that tests/record tests them without LCM.
find_package(CLI11 REQUIRED)

add_executable(gpmpc-record main.cpp)
target_link_libraries(gpmpc-record PRIVATE gpmpc::setup gpmpc::lcmtypes gpmpc::message_auth CLI11::CLI11)
gpmpc_set_warnings(gpmpc-record)
gpmpc_lcm_subscriber(gpmpc-record)
