// Whether this test binary is built with a sanitizer (ASan, TSan, MSan). Tests whose figure a
// sanitizer changes (an address-space cap its shadow memory does not fit under, RSS its
// quarantine grows, wall time it multiplies) skip or scale on it.
#pragma once

namespace artrack::testing {

#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
inline constexpr bool kSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer) || __has_feature(memory_sanitizer)
inline constexpr bool kSanitized = true;
#else
inline constexpr bool kSanitized = false;
#endif
#else
inline constexpr bool kSanitized = false;
#endif

}  // namespace artrack::testing
