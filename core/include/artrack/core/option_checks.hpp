// The one shape of an options check's reason, "NAME must be RANGE (got VALUE)", shared by every
// options struct's `bool is_valid(std::string* why = nullptr) const` in core, detect and track.
#pragma once

#include <cstdio>
#include <string>

namespace artrack::detail {

// Writes the reason into *why when asked for one; always false, so that a check reads
// `if (!(x >= 1)) return option_fails(why, "x", ">= 1", x);`.
inline bool option_fails(std::string* why, const char* name, const char* range, double value) {
  if (why) {
    char got[32];
    std::snprintf(got, sizeof got, "%.6g", value);
    *why = std::string(name) + " must be " + range + " (got " + got + ")";
  }
  return false;
}

// The same for a condition that is not a range (a null pointer, a non-finite vector).
inline bool option_fails(std::string* why, const char* text) {
  if (why) *why = text;
  return false;
}

}  // namespace artrack::detail
