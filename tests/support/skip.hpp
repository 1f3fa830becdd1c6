// Catch2 v2 has no skip. A test case that cannot run on this machine (its
// data is absent) calls skip_test(reason) and returns; the marker printed
// makes CTest report the case as skipped, never as passed
// (SKIP_REGULAR_EXPRESSION, set for every case in tests/CMakeLists.txt).
#pragma once

#include <iostream>
#include <string>

namespace gpmpc::test {

inline constexpr char kSkipMarker[] = "GPMPC_TEST_SKIPPED";

inline void skip_test(const std::string& reason) { std::cout << kSkipMarker << ": " << reason << std::endl; }

}  // namespace gpmpc::test
