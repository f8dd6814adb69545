// Geometry-aware test helpers: rotation angle and relative translation, failing on
// NaN, with named tolerances.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "artrack/core/metrics.hpp"
#include "artrack/core/pose.hpp"

namespace artrack::testing {

// Noise-free problems must be solved to (almost) machine precision: this is about 1e4 eps of
// accumulated round-off through SVDs and linear solves.
inline constexpr double kExactRotationRad = 1e-8;
inline constexpr double kExactRelativeTranslation = 1e-8;

inline ::testing::AssertionResult PoseNear(const Pose& truth, const Pose& estimate,
                                           double max_rotation_rad,
                                           double max_relative_translation) {
  const double er = rotation_error_rad(truth.rotation, estimate.rotation);
  const double et = relative_translation_error(truth.translation, estimate.translation);
  if (!std::isfinite(er) || !std::isfinite(et) || er > max_rotation_rad ||
      et > max_relative_translation)
    return ::testing::AssertionFailure()
           << "rotation error " << er << " rad (max " << max_rotation_rad
           << "), relative translation error " << et << " (max " << max_relative_translation << ")";
  return ::testing::AssertionSuccess();
}

inline double mean(const std::vector<double>& v) {
  double s = 0;
  for (double x : v) s += x;
  return v.empty() ? 0.0 : s / static_cast<double>(v.size());
}

inline double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

}  // namespace artrack::testing
