// Whether this test binary runs under AddressSanitizer, for the few tests
// that check data (not code paths) and take a sample of it there: the same
// code runs on every sample, some 40 times slower.
#pragma once

#if defined(__SANITIZE_ADDRESS__)
#define GPMPC_TEST_UNDER_ASAN 1
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
#define GPMPC_TEST_UNDER_ASAN 1
#endif
#endif
#ifndef GPMPC_TEST_UNDER_ASAN
#define GPMPC_TEST_UNDER_ASAN 0
#endif

namespace gpmpc::test {

inline constexpr bool kUnderAddressSanitizer = GPMPC_TEST_UNDER_ASAN != 0;

}  // namespace gpmpc::test
