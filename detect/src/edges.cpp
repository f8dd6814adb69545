#include "artrack/detect/edges.hpp"

#include "artrack/core/option_checks.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <opencv2/imgproc.hpp>

namespace artrack::detect {

bool EdgeSearchOptions::is_valid(std::string* why) const {
  const auto fails = [why](const char* name, const char* range, double value) {
    return detail::option_fails(why, name, range, value);
  };
  if (!(spacing_px > 0)) return fails("spacing_px", "> 0", spacing_px);
  if (!(range_px > 0)) return fails("range_px", "> 0", range_px);
  if (!(end_margin >= 0 && end_margin < 0.5)) return fails("end_margin", "in [0, 0.5)", end_margin);
  if (!(min_step > 0)) return fails("min_step", "> 0", min_step);
  if (!(inlier_px > 0)) return fails("inlier_px", "> 0", inlier_px);
  if (!(min_inlier_share > 0 && min_inlier_share <= 1))
    return fails("min_inlier_share", "in (0, 1]", min_inlier_share);
  if (!(min_inliers >= 2)) return fails("min_inliers", ">= 2", min_inliers);
  if (!(max_lines >= 1 && max_lines <= 8)) return fails("max_lines", "in [1, 8]", max_lines);
  return true;
}

EdgeImage::EdgeImage(const cv::Mat& gray, double sigma)
    : EdgeImage(gray, cv::Rect(0, 0, gray.cols, gray.rows), sigma) {}

EdgeImage::EdgeImage(const cv::Mat& gray, cv::Rect region, double sigma) {
  cv::Mat g;
  if (gray.channels() == 3)
    cv::cvtColor(gray, g, cv::COLOR_BGR2GRAY);
  else
    g = gray;
  region_ = region & cv::Rect(0, 0, g.cols, g.rows);
  image_ = cv::Mat::zeros(g.size(), CV_8U);
  if (region_.empty()) return;
  // Smoothed in 8 bits (the SIMD path: a quarter of the float path's time); reads interpolate.
  // The region's border reads the pixels around it (BORDER_ISOLATED off), as a full-frame
  // smoothing would.
  cv::Mat out = image_(region_);
  if (sigma > 0)
    cv::GaussianBlur(g(region_), out, cv::Size(0, 0), sigma);
  else
    g(region_).copyTo(out);
}

double EdgeImage::at(double x, double y) const {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const double fx = x - x0, fy = y - y0;
  const std::uint8_t* r0 = image_.ptr<std::uint8_t>(y0);
  const std::uint8_t* r1 = image_.ptr<std::uint8_t>(y0 + 1);
  return (1 - fy) * ((1 - fx) * r0[x0] + fx * r0[x0 + 1]) +
         fy * ((1 - fx) * r1[x0] + fx * r1[x0 + 1]);
}

namespace {

// Local maxima kept per sample and polarity, RANSAC draws, and the smallest cosine between a
// candidate line and the projected edge (15 degrees off at most).
constexpr size_t kCandidatesPerSample = 3;
constexpr int kRansacTrials = 100;
constexpr double kMinDirectionCos = 0.966;

struct Line {
  cv::Point2d point, direction;  // unit direction
  double distance(cv::Point2d p) const {
    const cv::Point2d d = p - point;
    return std::abs(d.x * direction.y - d.y * direction.x);
  }
};

// Total least squares: the line through the centroid along the principal direction.
Line fit_line(const std::vector<cv::Point2d>& points) {
  cv::Point2d c(0, 0);
  for (const auto& p : points) c += p;
  c *= 1.0 / static_cast<double>(points.size());
  double sxx = 0, sxy = 0, syy = 0;
  for (const auto& p : points) {
    const cv::Point2d d = p - c;
    sxx += d.x * d.x;
    sxy += d.x * d.y;
    syy += d.y * d.y;
  }
  const double angle = 0.5 * std::atan2(2 * sxy, sxx - syy);
  return {c, {std::cos(angle), std::sin(angle)}};
}

// A local maximum of the gradient along the normal at one sample.
struct Candidate {
  cv::Point2d point;
  double strength;
};
using SampleCandidates = std::vector<std::vector<Candidate>>;  // [sample][candidate]

// Per sample and polarity, the strongest few local maxima of the gradient along n: the edge
// sought is not always the strongest step near it (printed texture, shadows), but it is a
// local maximum at most samples, and the line through most samples picks it. Samples whose
// profile would read outside the smoothed region are skipped.
template <class Read>
void collect_candidates(const Read& at, const cv::Rect& region, cv::Point2d a, cv::Point2d u,
                        cv::Point2d n, int range, double lo, double hi,
                        const EdgeSearchOptions& options, SampleCandidates candidates[2]) {
  std::vector<double> profile(2 * range + 3), step(2 * range + 1);
  for (double s = lo; s <= hi; s += options.spacing_px) {
    const cv::Point2d base = a + u * s;
    const cv::Point2d far1 = base + n * (range + 1.0), far2 = base - n * (range + 1.0);
    if (std::min(far1.x, far2.x) < region.x + 1 || std::min(far1.y, far2.y) < region.y + 1 ||
        std::max(far1.x, far2.x) > region.x + region.width - 2 ||
        std::max(far1.y, far2.y) > region.y + region.height - 2)
      continue;
    for (int k = -range - 1; k <= range + 1; ++k) {
      const cv::Point2d p = base + n * static_cast<double>(k);
      profile[k + range + 1] = at(p.x, p.y);
    }
    for (int k = -range; k <= range; ++k)
      step[k + range] = (profile[k + range + 2] - profile[k + range]) / 2;  // along +n
    for (int pol = 0; pol < 2; ++pol) {
      const double sign = pol == 0 ? 1.0 : -1.0;  // pol 0: brighter towards +n (the left)
      std::vector<Candidate> found;
      // Interior maxima only: a gradient still rising at the end of the range peaks outside it.
      for (int k = 1; k < 2 * range; ++k) {
        const double c = sign * step[k];
        const double l = sign * step[k - 1], r = sign * step[k + 1];
        if (!(c > options.min_step && c >= l && c > r)) continue;
        double delta = 0;  // parabola through the peak and its neighbours
        const double den = l - 2 * c + r;
        if (den < 0) delta = std::clamp(0.5 * (l - r) / den, -0.5, 0.5);
        found.push_back({base + n * (k - range + delta), c});
      }
      std::sort(found.begin(), found.end(),
                [](const Candidate& x, const Candidate& y) { return x.strength > y.strength; });
      if (found.size() > kCandidatesPerSample) found.resize(kCandidatesPerSample);
      candidates[pol].push_back(std::move(found));
    }
  }
}

struct Hypothesis {
  int count = 0;
  double strength = 0;
  Line line;
  int pol = 0;
};

// A line's support: the samples with a candidate within inlier_px of it (each sample counts
// once, by its nearest candidate), their summed strength breaking ties.
Hypothesis support(const SampleCandidates& samples, const Line& line, int pol, double inlier_px,
                   std::vector<cv::Point2d>* points, double* strength_sum = nullptr) {
  Hypothesis h;
  h.line = line;
  h.pol = pol;
  for (const auto& sample : samples) {
    const Candidate* nearest = nullptr;
    double nearest_d = inlier_px;
    for (const auto& c : sample) {
      const double d = line.distance(c.point);
      if (d < nearest_d) {
        nearest_d = d;
        nearest = &c;
      }
    }
    if (nearest == nullptr) continue;
    ++h.count;
    h.strength += nearest->strength;
    if (points) points->push_back(nearest->point);
    if (strength_sum) *strength_sum += nearest->strength;
  }
  return h;
}

// RANSAC per polarity on pairs of candidates from different samples, drawn by a fixed LCG so
// that a frame always gives the same result; lines far from the projected edge's direction u
// are not this edge. polarity > 0 / < 0 searches one polarity only.
Hypothesis best_line(const SampleCandidates candidates[2], cv::Point2d u, int samples,
                     int polarity, double inlier_px) {
  Hypothesis best;
  for (int pol = 0; pol < 2; ++pol) {
    if ((polarity > 0 && pol == 1) || (polarity < 0 && pol == 0)) continue;
    std::vector<std::pair<int, int>> flat;  // (sample, candidate)
    for (size_t i = 0; i < candidates[pol].size(); ++i)
      for (size_t j = 0; j < candidates[pol][i].size(); ++j)
        flat.emplace_back(static_cast<int>(i), static_cast<int>(j));
    if (flat.size() < 2) continue;
    std::uint32_t state = 12345;
    auto next = [&] {
      state = state * 1664525u + 1013904223u;
      return (state >> 8) % flat.size();
    };
    for (int t = 0; t < kRansacTrials; ++t) {
      const auto [si, ci] = flat[next()];
      const auto [sj, cj] = flat[next()];
      if (si == sj) continue;
      const cv::Point2d p = candidates[pol][si][ci].point, q = candidates[pol][sj][cj].point;
      const cv::Point2d d = q - p;
      const double len = std::hypot(d.x, d.y);
      if (len < 1e-9 || std::abs(d.dot(u)) < kMinDirectionCos * len) continue;
      const Hypothesis h = support(candidates[pol], {p, d * (1.0 / len)}, pol, inlier_px, nullptr);
      if (h.count > best.count || (h.count == best.count && h.strength > best.strength))
        best = h;
      if (best.count == samples && best.pol == pol) break;  // every sample agrees
    }
  }
  return best;
}


// The least-squares line on a hypothesis' support, one re-selection about it, the final fit;
// found is false when the support falls below `need`.
EdgeObservation finish_line(const SampleCandidates& candidates, const Hypothesis& best, int need,
                            double inlier_px, cv::Point2d a, cv::Point2d b) {
  EdgeObservation out;
  std::vector<cv::Point2d> kept;
  support(candidates, best.line, best.pol, inlier_px, &kept);
  Line line = fit_line(kept);
  kept.clear();
  double strength_sum = 0;
  support(candidates, line, best.pol, inlier_px, &kept, &strength_sum);
  if (static_cast<int>(kept.size()) < need) return out;
  out.strength = strength_sum / static_cast<double>(kept.size());
  line = fit_line(kept);
  double ss = 0;
  for (const auto& p : kept) ss += line.distance(p) * line.distance(p);
  out.rms_px = std::sqrt(ss / static_cast<double>(kept.size()));
  out.inliers = static_cast<int>(kept.size());
  auto foot = [&](cv::Point2d p) {
    return line.point + line.direction * (p - line.point).dot(line.direction);
  };
  out.a = foot(a);
  out.b = foot(b);
  out.polarity = best.pol == 0 ? 1 : -1;
  out.points = std::move(kept);
  out.found = true;
  return out;
}

}  // namespace

// The steps: candidates along the normals (collect_candidates), the best-supported line
// (best_line), then least squares on its support, one re-selection about that line, the final
// fit (finish_line). With max_lines > 1 the lines' inliers are taken out and the next line is
// sought among the rest, and the one returned is the best supported or the nearest.
EdgeObservation EdgeImage::search(cv::Point2d a, cv::Point2d b, const EdgeSearchOptions& options,
                                  int polarity) const {
  EdgeObservation out;
  const cv::Point2d ab = b - a;
  const double length = std::hypot(ab.x, ab.y);
  if (!(length > 2 * options.spacing_px)) return out;
  const cv::Point2d u = ab * (1.0 / length);
  const cv::Point2d n(-u.y, u.x);  // the normal, to the left of a -> b in image coordinates
  const int range = static_cast<int>(std::ceil(options.range_px));
  const double lo = options.end_margin * length, hi = (1 - options.end_margin) * length;

  SampleCandidates candidates[2];  // [polarity][sample]
  collect_candidates([this](double x, double y) { return at(x, y); }, region_, a, u, n, range, lo,
                     hi, options, candidates);
  out.samples = static_cast<int>(candidates[0].size());
  const int need = std::max(options.min_inliers,
                            static_cast<int>(std::ceil(options.min_inlier_share * out.samples)));
  if (out.samples < need) return out;

  const int samples = out.samples;
  double nearest_px = std::numeric_limits<double>::infinity();
  for (int k = 0; k < options.max_lines; ++k) {
    const Hypothesis best = best_line(candidates, u, samples, polarity, options.inlier_px);
    if (best.count < need) break;
    EdgeObservation line = finish_line(candidates[best.pol], best, need, options.inlier_px, a, b);
    if (!line.found) break;
    line.samples = samples;
    // How far the line lies from the projected edge: RMS of its two feet's offsets.
    const double off = std::sqrt((std::pow(cv::norm(line.a - a), 2) + std::pow(cv::norm(line.b - b), 2)) / 2);
    if (k == 0 || (options.nearest && off < nearest_px)) {
      nearest_px = off;
      out = line;
    }
    if (!options.nearest) break;
    // The next draws are among the rest: this line's inliers are taken out, and so are the
    // candidates further from the projected edge than a line nearer than the nearest so far can
    // reach (its ends' offsets are at most sqrt 2 times their RMS, its inliers within inlier_px
    // of it), which also ends the search early where no nearer step is left.
    const double reach = std::sqrt(2.0) * nearest_px + options.inlier_px;
    for (auto& polarity_samples : candidates)
      for (auto& sample : polarity_samples)
        sample.erase(std::remove_if(sample.begin(), sample.end(),
                                    [&](const Candidate& c) {
                                      return std::abs((c.point - a).dot(n)) > reach ||
                                             std::find(line.points.begin(), line.points.end(),
                                                       c.point) != line.points.end();
                                    }),
                     sample.end());
  }
  return out;
}

std::vector<double> EdgeImage::parallel_steps(const EdgeObservation& o, double gap_px,
                                              double reach_px, double share,
                                              const EdgeSearchOptions& options) const {
  std::vector<double> out;
  const cv::Point2d ab = o.b - o.a;
  const double length = std::hypot(ab.x, ab.y);
  if (!(length > 2 * options.spacing_px)) return out;
  const cv::Point2d u = ab * (1.0 / length);
  const cv::Point2d n(-u.y, u.x);
  const int far = static_cast<int>(std::ceil(gap_px + reach_px));
  const int near = static_cast<int>(std::ceil(gap_px));
  const double lo = options.end_margin * length, hi = (1 - options.end_margin) * length;
  // Per side, a histogram of the strongest maximum's offset (1 px bins).
  std::vector<int> bins[2] = {std::vector<int>(static_cast<size_t>(far + 2), 0),
                              std::vector<int>(static_cast<size_t>(far + 2), 0)};
  std::vector<double> sums[2] = {std::vector<double>(static_cast<size_t>(far + 2), 0.0),
                                 std::vector<double>(static_cast<size_t>(far + 2), 0.0)};
  std::vector<double> profile(static_cast<size_t>(2 * far + 3));
  int samples = 0;
  for (double s = lo; s <= hi; s += options.spacing_px) {
    const cv::Point2d base = o.a + u * s;
    const cv::Point2d f1 = base + n * (far + 1.0), f2 = base - n * (far + 1.0);
    if (std::min(f1.x, f2.x) < region_.x + 1 || std::min(f1.y, f2.y) < region_.y + 1 ||
        std::max(f1.x, f2.x) > region_.x + region_.width - 2 ||
        std::max(f1.y, f2.y) > region_.y + region_.height - 2)
      continue;
    ++samples;
    for (int k = -far - 1; k <= far + 1; ++k) {
      const cv::Point2d p = base + n * static_cast<double>(k);
      profile[static_cast<size_t>(k + far + 1)] = at(p.x, p.y);
    }
    auto step = [&](int k) {
      return std::abs(profile[static_cast<size_t>(k + far + 2)] - profile[static_cast<size_t>(k + far)]) / 2;
    };
    for (int side = 0; side < 2; ++side) {
      const int sign = side == 0 ? 1 : -1;
      int best_k = 0;
      double best = options.min_step;
      for (int d = near; d < far; ++d) {
        const int k = sign * d;
        const double c = step(k);
        if (c > best && c >= step(k - 1) && c >= step(k + 1)) {
          best = c;
          best_k = d;
        }
      }
      if (best_k > 0) {
        ++bins[side][static_cast<size_t>(best_k)];
        sums[side][static_cast<size_t>(best_k)] += best_k;
      }
    }
  }
  if (samples == 0) return out;
  for (int side = 0; side < 2; ++side) {
    int best_count = 0;
    double best_offset = 0;
    for (int d = near; d < far; ++d) {  // a bin and its neighbours (within a pixel)
      int count = 0;
      double sum = 0;
      for (int e = std::max(near, d - 1); e <= std::min(far, d + 1); ++e) {
        count += bins[side][static_cast<size_t>(e)];
        sum += sums[side][static_cast<size_t>(e)];
      }
      if (count > best_count) {
        best_count = count;
        best_offset = sum / count;
      }
    }
    if (best_count >= share * samples) out.push_back(side == 0 ? best_offset : -best_offset);
  }
  return out;
}

}  // namespace artrack::detect
