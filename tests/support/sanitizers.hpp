// Whether this test binary runs under AddressSanitizer, for the few tests
// that check data (not code paths) and take a sample of it there: the same
// code runs on every sample, some 40 times slower.
#pragma once

namespace gpmpc::test {

#if defined(__SANITIZE_ADDRESS__)
inline constexpr bool kUnderAddressSanitizer = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer)
inline constexpr bool kUnderAddressSanitizer = true;
#else
inline constexpr bool kUnderAddressSanitizer = false;
#endif
#else
inline constexpr bool kUnderAddressSanitizer = false;
#endif

}  // namespace gpmpc::test
