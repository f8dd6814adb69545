#include "artrack/detect/blobs.hpp"

#include "artrack/core/option_checks.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <opencv2/imgproc.hpp>

namespace artrack::detect {
namespace {

// Zeroth, first and second moments of a pixel set (pixel centres at integer coordinates), exact
// in integers whatever the order pixels and sets are added in.
struct Moments {
  int64_t n = 0, sx = 0, sy = 0, sxx = 0, sxy = 0, syy = 0;
  void add(int64_t x, int64_t y) {
    ++n;
    sx += x;
    sy += y;
    sxx += x * x;
    sxy += x * y;
    syy += y * y;
  }
  void add(const Moments& o) {
    n += o.n;
    sx += o.sx;
    sy += o.sy;
    sxx += o.sxx;
    sxy += o.sxy;
    syy += o.syy;
  }
};

// The ellipse with a pixel set's first and second moments. Each pixel is a unit square, so 1/12
// is added to each variance: a single row of k pixels then measures k wide, not k - 1.
struct Ellipse {
  double cx = 0, cy = 0;
  double major = 0, minor = 0;  // semi-axes: 2 sqrt(eigenvalue), the boundary of a uniform ellipse
  double angle = 0;
  double ratio = 0, fill = 0;
};

Ellipse ellipse_of(const Moments& m, bool with_angle) {
  Ellipse e;
  const double n = static_cast<double>(m.n);
  e.cx = static_cast<double>(m.sx) / n;
  e.cy = static_cast<double>(m.sy) / n;
  const double cxx = static_cast<double>(m.sxx) / n - e.cx * e.cx + 1.0 / 12;
  const double cyy = static_cast<double>(m.syy) / n - e.cy * e.cy + 1.0 / 12;
  const double cxy = static_cast<double>(m.sxy) / n - e.cx * e.cy;
  const double half = 0.5 * (cxx + cyy);
  const double d = std::sqrt(std::max(0.0, 0.25 * (cxx - cyy) * (cxx - cyy) + cxy * cxy));
  const double l1 = half + d, l2 = std::max(half - d, 1.0 / 12);
  e.major = 2 * std::sqrt(l1);
  e.minor = 2 * std::sqrt(l2);
  e.ratio = e.minor / e.major;
  e.fill = n / (CV_PI * e.major * e.minor);
  if (with_angle) e.angle = 0.5 * std::atan2(2 * cxy, cxx - cyy);
  return e;
}

// A region taken as a candidate dot: its moments at the level it was taken.
struct Candidate {
  Moments region;
  int level = 0;  // the water level when it was taken (the saddle, or where it stopped being a dot)
};

// Reused between calls on the same thread: every frame would otherwise allocate (and fault in)
// four ints and a byte a pixel.
struct Scratch {
  std::vector<Candidate> candidates;
  std::vector<float> ring_dx, ring_dy, ring_v, residual, values;
  // The seeded floods: per pixel, the flood that queued it and the flood that took it in (ids
  // increase across calls, so nothing is cleared per frame), the water level when it was taken
  // in, and where steepest ascent from it ends (with the call that found it).
  std::vector<int32_t> queued, taken, climbed, climbed_in;
  std::vector<uint8_t> reached;
  int32_t next_id = 1;
  int32_t call = 0;
  std::vector<int32_t> buckets[256];
  std::vector<int32_t> maxima, sorted, path;
  cv::Mat smooth, block_min;
};

// Seeded floods (the component tree's branches one at a time). Seeds: pixels whose 3 x 3 mean
// stands (min_contrast - 1) sigma above the darkest 3 x 3 mean within 8..16 px (a dot's core,
// or, for a large dot, its inner rim); from each, steepest ascent to a local maximum of the raw
// image. From each maximum, brightest first, a flood in decreasing grey level (a priority queue
// of 256 buckets) grows the branch's region level by level, as the component tree would, until
// it meets a higher branch (a pixel brighter than its peak, or one an earlier flood took in: the
// saddle), grows past max_area, or has stopped being a dot. The work is that of the dots and
// their surroundings, not of every pixel of the frame (a whole-frame union-find tree, Najman &
// Couprie 2006, cost ~5x more here).
class Flooder {
 public:
  Flooder(const cv::Mat& img, const BlobOptions& o, double sigma, Scratch& s)
      : img_(img), o_(o), dynamics_(o.min_contrast * sigma), s_(s), W_(img.cols), H_(img.rows) {}

  void run(double sigma) {
    const int N = W_ * H_;
    if (static_cast<int>(s_.queued.size()) != N || s_.next_id > (1 << 30)) {
      s_.queued.assign(N, 0);
      s_.taken.assign(N, 0);
      s_.climbed.assign(N, 0);
      s_.climbed_in.assign(N, 0);
      s_.reached.assign(N, 0);
      s_.next_id = 1;
      s_.call = 0;
    }
    ++s_.call;
    first_id_ = s_.next_id;
    s_.candidates.clear();
    s_.maxima.clear();
    // The 3 x 3 means at every other pixel of every other row (a dot that can pass the contrast
    // test, 5 sigma on the 3 x 3 mean at its centre, keeps 4 sigma over at least the 3 x 3
    // pixels there, so this grid still meets it), their minimum over 8 x 8 px blocks, then over
    // each block's neighbours.
    const int gw = (W_ + 1) / 2, gh = (H_ + 1) / 2;
    s_.smooth.create(gh, gw, CV_8UC1);
    for (int gy = 0; gy < gh; ++gy) {
      const int y = std::clamp(2 * gy, 1, H_ - 2);
      const uint8_t* r0 = img_.ptr<uint8_t>(y - 1);
      const uint8_t* r1 = img_.ptr<uint8_t>(y);
      const uint8_t* r2 = img_.ptr<uint8_t>(y + 1);
      uint8_t* out = s_.smooth.ptr<uint8_t>(gy);
      for (int gx = 0; gx < gw; ++gx) {
        const int x = std::clamp(2 * gx, 1, W_ - 2);
        const int sum = r0[x - 1] + r0[x] + r0[x + 1] + r1[x - 1] + r1[x] + r1[x + 1] + r2[x - 1] +
                        r2[x] + r2[x + 1];
        out[gx] = static_cast<uint8_t>((sum + 4) / 9);
      }
    }
    const int bw = (gw + 3) / 4, bh = (gh + 3) / 4;
    s_.block_min.create(bh, bw, CV_8UC1);
    s_.block_min.setTo(255);
    for (int gy = 0; gy < gh; ++gy) {
      const uint8_t* row = s_.smooth.ptr<uint8_t>(gy);
      uint8_t* b = s_.block_min.ptr<uint8_t>(gy >> 2);
      for (int gx = 0; gx < gw; ++gx) b[gx >> 2] = std::min(b[gx >> 2], row[gx]);
    }
    cv::erode(s_.block_min, s_.block_min, cv::Mat(), cv::Point(-1, -1), 1, cv::BORDER_REPLICATE);
    const int seed_step = static_cast<int>(std::ceil((o_.min_contrast - 1) * sigma));
    for (int gy = 0; gy < gh; ++gy) {
      const uint8_t* row = s_.smooth.ptr<uint8_t>(gy);
      const uint8_t* b = s_.block_min.ptr<uint8_t>(gy >> 2);
      const int y = std::min(2 * gy, H_ - 1);
      for (int gx = 0; gx < gw; ++gx)
        if (row[gx] >= b[gx >> 2] + seed_step) add_maximum(climb(y * W_ + std::min(2 * gx, W_ - 1)));
    }
    // Brightest first (a counting sort; equal peaks in the order they were found).
    int count[257] = {0};
    for (int m : s_.maxima) ++count[255 - value(m) + 1];
    for (int v = 1; v <= 256; ++v) count[v] += count[v - 1];
    s_.sorted.resize(s_.maxima.size());
    for (int m : s_.maxima) s_.sorted[static_cast<size_t>(count[255 - value(m)]++)] = m;
    for (int m : s_.sorted) {
      // Taken in by a brighter branch's flood at a water level within the dynamics of this
      // peak: its own branch meets that one (at the saddle, no lower than that level) before it
      // could stand out.
      if (s_.taken[m] >= first_id_ && img_.data[m] - s_.reached[m] < dynamics_) continue;
      flood(m);
    }
  }

 private:
  int value(int p) const { return img_.data[p]; }  // img_ is continuous

  // Steepest ascent (8 neighbours) to a local maximum, remembered for every pixel on the way.
  int climb(int p) {
    s_.path.clear();
    while (true) {
      if (s_.climbed_in[p] == s_.call) {
        p = s_.climbed[p];
        break;
      }
      s_.path.push_back(p);
      const int x = p % W_, y = p / W_;
      int best = p;
      if (x > 0 && y > 0 && x + 1 < W_ && y + 1 < H_) {
        for (const int q : {p - W_ - 1, p - W_, p - W_ + 1, p - 1, p + 1, p + W_ - 1, p + W_,
                            p + W_ + 1})
          if (value(q) > value(best)) best = q;
      } else {
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int xx = x + dx, yy = y + dy;
            if (xx < 0 || yy < 0 || xx >= W_ || yy >= H_) continue;
            const int q = yy * W_ + xx;
            if (value(q) > value(best)) best = q;
          }
      }
      if (best == p) break;
      p = best;
    }
    for (int q : s_.path) {
      s_.climbed[q] = p;
      s_.climbed_in[q] = s_.call;
    }
    return p;
  }
  void add_maximum(int m) {
    // A maximum reached for the first time in this call: its own entry points to itself.
    if (s_.climbed_in[m] == s_.call && s_.climbed[m] == m && s_.queued[m] != -s_.call) {
      s_.queued[m] = -s_.call;  // listed (no flood id is negative)
      s_.maxima.push_back(m);
    }
  }

  void push(int p) {
    const int v = value(p);
    s_.buckets[v].push_back(p);
    top_ = std::max(top_, v);
    hi_ = std::max(hi_, v);
    lo_ = std::min(lo_, v);
  }

  void flood(int start) {
    int m = start;
    attempts_from_ = s_.next_id;
    for (int attempt = 0; attempt < 16; ++attempt) {
      const int higher = flood_from(m);
      if (higher < 0) return;
      // A brighter pixel no flood has taken, within the dynamics of the start: a higher peak
      // of the same top that no seed climbed to (a noisy top has many maxima, each with a basin
      // of a few pixels). The branch is flooded from that peak instead.
      m = climb(higher);
      if (s_.taken[m] >= first_id_ && s_.taken[m] < attempts_from_) return;
    }
  }

  // Returns -1, or a pixel brighter than the start, within its dynamics, that no earlier flood
  // has taken.
  int flood_from(int m) {
    const int id = s_.next_id++;
    const int peak = value(m);
    int level = peak;
    Moments region, snap;
    bool has_snap = false;
    top_ = hi_ = -1;
    lo_ = 256;
    s_.queued[m] = id;
    push(m);
    int result = -1;
    enum class Step { go, stop };
    int64_t emitted = 0;  // the area of the last candidate taken from this branch
    int sized_at = -1;    // the level where the region first had min_area
    // The region at `level` is complete: test it.
    auto complete = [&]() {
      // A dot taken, none since, and the region now twice its size: it has merged with its
      // surroundings, and nothing further down is that dot.
      if (!has_snap && emitted > 0 && region.n > 2 * emitted + 64) return Step::stop;
      if (static_cast<double>(region.n) < o_.min_area) return Step::go;
      if (sized_at < 0) sized_at = level;
      // Never dot-like over twice the dynamics a dot needs, from the level where it first had
      // the area to be judged: texture or a ridge, not a dot (whose top, noisy or not, is a
      // compact region within a few sigma of its peak).
      if (!has_snap && emitted == 0 && sized_at - level >= 2 * dynamics_) return Step::stop;
      if (static_cast<double>(region.n) <= o_.max_area) {
        const Ellipse e = ellipse_of(region, false);
        if (e.ratio >= o_.min_axis_ratio && e.fill >= o_.min_fill) {
          snap = region;
          has_snap = true;
          return Step::go;
        }
      }
      if (static_cast<double>(region.n) > o_.max_area) {
        if (has_snap && peak - level >= dynamics_) s_.candidates.push_back({snap, level});
        return Step::stop;
      }
      // Not a dot (any more). Once the branch stands out this is a dot's base: the last
      // dot-like state is a candidate (a later, larger one may replace it: a noisy top with
      // holes fails, then fills in). Before that, it was a fragment near the peak.
      if (has_snap && peak - level >= dynamics_) {
        s_.candidates.push_back({snap, level});
        emitted = snap.n;
      }
      has_snap = false;
      return Step::go;
    };
    while (true) {
      while (top_ >= 0 && s_.buckets[top_].empty()) --top_;
      if (top_ < 0) {  // the whole image
        if (complete() == Step::go && has_snap && peak - level >= dynamics_)
          s_.candidates.push_back({snap, level});
        break;
      }
      const int v = top_;
      const int q = s_.buckets[v].back();
      s_.buckets[v].pop_back();
      const bool earlier = s_.taken[q] >= first_id_ && s_.taken[q] < attempts_from_;
      if (v > peak && !earlier && peak - level < dynamics_) {  // still on this branch's top
        result = q;
        break;
      }
      if (v < level) {
        if (complete() == Step::stop) break;
        level = v;
      }
      // Another branch, higher (the elder rule; among equal peaks the one flooded first):
      // a pixel brighter than the peak, or one an earlier flood took in at a water level no
      // lower than this one. The saddle is here. An equal peak not yet flooded is taken in.
      if (v > peak || (earlier && s_.reached[q] >= level)) {
        if (has_snap && peak - level >= dynamics_) s_.candidates.push_back({snap, level});
        break;
      }
      const int x = q % W_, y = q / W_;
      region.add(x, y);
      s_.taken[q] = id;
      s_.reached[q] = static_cast<uint8_t>(level);
      if (static_cast<double>(region.n) > o_.max_area) {
        if (has_snap && peak - level >= dynamics_) s_.candidates.push_back({snap, level});
        break;
      }
      // Within one grey level the region may spread over a whole background (a level of a
      // noisy or flat one is connected): past twice the last dot-like state (and 64 px) it is
      // no longer that dot, which is taken if it stands out, as on a failed test.
      if (has_snap && region.n > 2 * snap.n + 64) {
        if (peak - level >= dynamics_) {
          s_.candidates.push_back({snap, level});
          break;
        }
        has_snap = false;
      }
      if (!has_snap && emitted > 0 && region.n > 2 * emitted + 64) break;
      if (x > 0 && s_.queued[q - 1] != id) s_.queued[q - 1] = id, push(q - 1);
      if (x + 1 < W_ && s_.queued[q + 1] != id) s_.queued[q + 1] = id, push(q + 1);
      if (y > 0 && s_.queued[q - W_] != id) s_.queued[q - W_] = id, push(q - W_);
      if (y + 1 < H_ && s_.queued[q + W_] != id) s_.queued[q + W_] = id, push(q + W_);
    }
    for (int v = std::max(lo_, 0); v <= hi_; ++v) s_.buckets[v].clear();
    return result;
  }

  const cv::Mat& img_;
  const BlobOptions& o_;
  const double dynamics_;
  Scratch& s_;
  const int W_, H_;
  int32_t first_id_ = 0;      // the first flood of this call
  int32_t attempts_from_ = 0;  // the first flood of the current maximum's attempts
  int top_ = -1, hi_ = -1, lo_ = 256;
 public:
  long popped_ = 0, floods_ = 0;
};

// A least-squares plane v = b0 + b1 dx + b2 dy over the selected ring pixels.
bool fit_plane(const Scratch& s, const std::vector<uint8_t>& use, cv::Vec3d& plane) {
  cv::Matx33d a = cv::Matx33d::zeros();
  cv::Vec3d b(0, 0, 0);
  int count = 0;
  for (size_t i = 0; i < s.ring_v.size(); ++i) {
    if (!use[i]) continue;
    const double f[3] = {1.0, s.ring_dx[i], s.ring_dy[i]};
    for (int r = 0; r < 3; ++r) {
      b[r] += f[r] * s.ring_v[i];
      for (int c = 0; c < 3; ++c) a(r, c) += f[r] * f[c];
    }
    ++count;
  }
  if (count < 8) return false;
  cv::Vec3d x;
  if (!cv::solve(a, b, x, cv::DECOMP_CHOLESKY)) return false;
  plane = x;
  return true;
}

double median_of(std::vector<float>& v) {
  if (v.empty()) return 0;
  auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

}  // namespace

double estimate_noise_sigma(const cv::Mat& gray) {
  CV_Assert(gray.type() == CV_8UC1);
  // Immerkaer 1996: the mask [1 -2 1; -2 4 -2; 1 -2 1] cancels planes and, nearly, smooth
  // shading; on white noise its response has sigma 6 sigma. The median of |response| (0.6745
  // of its sigma for Gaussian noise) rather than the mean keeps edges and texture, which give
  // large responses on a minority of pixels, out. Every fourth row is enough.
  static constexpr int kBins = 4081;
  std::vector<int> hist(kBins, 0);
  int64_t count = 0;
  for (int y = 1; y + 1 < gray.rows; y += 4) {
    const uint8_t* a = gray.ptr<uint8_t>(y - 1);
    const uint8_t* b = gray.ptr<uint8_t>(y);
    const uint8_t* c = gray.ptr<uint8_t>(y + 1);
    for (int x = 1; x + 1 < gray.cols; ++x) {
      const int r = a[x - 1] - 2 * a[x] + a[x + 1] - 2 * (b[x - 1] + b[x + 1]) + 4 * b[x] +
                    c[x - 1] - 2 * c[x] + c[x + 1];
      ++hist[r < 0 ? -r : r];
      ++count;
    }
  }
  if (count == 0) return 0;
  int64_t seen = 0;
  for (int r = 0; r < kBins; ++r) {
    seen += hist[r];
    if (2 * seen >= count) {
      // The response is an integer: centre the median within its bin.
      const double below = static_cast<double>(seen - hist[r]);
      const double within =
          hist[r] > 0 ? (0.5 * static_cast<double>(count) - below) / hist[r] : 0.5;
      const double median = std::max(0.0, r - 0.5 + within);
      return median / (0.6745 * 6);
    }
  }
  return 0;
}

bool BlobOptions::is_valid(std::string* why) const {
  const auto fails = [why](const char* name, const char* range, double value) {
    return detail::option_fails(why, name, range, value);
  };
  if (!(min_area > 0 && std::isfinite(min_area)))
    return fails("min_area", "finite and > 0", min_area);
  if (!(max_area >= min_area && std::isfinite(max_area)))
    return fails("max_area", "finite and >= min_area", max_area);
  if (!(min_axis_ratio >= 0 && min_axis_ratio <= 1))
    return fails("min_axis_ratio", "in [0, 1]", min_axis_ratio);
  if (!(min_fill >= 0 && min_fill <= 1)) return fails("min_fill", "in [0, 1]", min_fill);
  if (!(min_contrast >= 0 && std::isfinite(min_contrast)))
    return fails("min_contrast", "finite and >= 0", min_contrast);
  if (!std::isfinite(noise_sigma))
    return fails("noise_sigma", "finite (<= 0: estimated from the frame)", noise_sigma);
  return true;
}

// Long (about 175 lines): the flooding is its own class (Flooder); what stays here, the ring test
// of each candidate and the choice of one blob per dot, shares the candidates and the scratch.
std::vector<Blob> detect_blob_details(const cv::Mat& gray, const BlobOptions& options) {
  CV_Assert(gray.type() == CV_8UC1);
  if (!options.is_valid()) return {};
  thread_local Scratch scratch;
  Scratch& s = scratch;
  cv::Mat img;  // dark spots are the bright ones of the negative
  if (options.bright)
    img = gray.isContinuous() ? gray : gray.clone();
  else
    cv::bitwise_not(gray, img);
  const double sigma =
      std::max(1.0, options.noise_sigma > 0 ? options.noise_sigma : estimate_noise_sigma(img));

  Flooder(img, options, sigma, s).run(sigma);

  // Each candidate against its surroundings: a ring a little outside its moment ellipse, clear
  // of the blurred rim (2 px) and at least 3 px wide, gives the local background as a plane
  // (shading and gradients), fitted robustly (clutter, such as the edge of a bright area, may
  // cover part of the ring).
  std::vector<Blob> found;
  std::vector<uint8_t> use;
  for (const Candidate& c : s.candidates) {
    const Ellipse e = ellipse_of(c.region, true);
    {
      // A first, cheap contrast test: the 3 x 3 mean at the region's centroid over the level
      // where the branch was taken (which lies a sigma or two over a flat background, so 2
      // sigma are allowed for; the ring's test below is the real one).
      const int ux = std::clamp(static_cast<int>(std::lround(e.cx)), 1, img.cols - 2);
      const int uy = std::clamp(static_cast<int>(std::lround(e.cy)), 1, img.rows - 2);
      int sum = 0;
      for (int y = uy - 1; y <= uy + 1; ++y)
        for (int x = ux - 1; x <= ux + 1; ++x) sum += img.at<uint8_t>(y, x);
      if (sum / 9.0 - c.level < (options.min_contrast - 2) * sigma) continue;
    }
    const double gap = 2, width = std::max(3.0, 0.25 * e.minor);
    const double ai = e.major + gap, bi = e.minor + gap;
    const double ao = ai + width, bo = bi + width;
    const double iai2 = 1 / (ai * ai), ibi2 = 1 / (bi * bi), iao2 = 1 / (ao * ao), ibo2 = 1 / (bo * bo);
    const double ca = std::cos(e.angle), sa = std::sin(e.angle);
    const double hx = std::sqrt(ao * ao * ca * ca + bo * bo * sa * sa);
    const double hy = std::sqrt(ao * ao * sa * sa + bo * bo * ca * ca);
    const int x0 = std::max(0, static_cast<int>(std::floor(e.cx - hx)));
    const int x1 = std::min(img.cols - 1, static_cast<int>(std::ceil(e.cx + hx)));
    const int y0 = std::max(0, static_cast<int>(std::floor(e.cy - hy)));
    const int y1 = std::min(img.rows - 1, static_cast<int>(std::ceil(e.cy + hy)));
    s.ring_dx.clear();
    s.ring_dy.clear();
    s.ring_v.clear();
    for (int y = y0; y <= y1; ++y) {
      const uint8_t* row = img.ptr<uint8_t>(y);
      const double dy = y - e.cy;
      for (int x = x0; x <= x1; ++x) {
        const double dx = x - e.cx;
        const double u = dx * ca + dy * sa, w = -dx * sa + dy * ca;
        if (u * u * iai2 + w * w * ibi2 <= 1) continue;
        if (u * u * iao2 + w * w * ibo2 > 1) continue;
        s.ring_dx.push_back(static_cast<float>(dx));
        s.ring_dy.push_back(static_cast<float>(dy));
        s.ring_v.push_back(row[x]);
      }
    }
    const size_t m = s.ring_v.size();
    if (m < 8) continue;
    // Start from the median level, keep the pixels within 3 sigma of it (sigma: the image noise
    // or the ring's own spread, whichever is larger), fit a plane, and select once more.
    s.values.assign(s.ring_v.begin(), s.ring_v.end());
    const double level = median_of(s.values);
    for (size_t i = 0; i < m; ++i) s.values[i] = std::abs(s.ring_v[i] - static_cast<float>(level));
    const double spread = 1.4826 * median_of(s.values);
    use.assign(m, 0);
    double cut = 3 * std::max(sigma, spread);
    for (size_t i = 0; i < m; ++i) use[i] = std::abs(s.ring_v[i] - level) <= cut;
    cv::Vec3d plane(level, 0, 0);
    double ring_sigma = spread;
    if (fit_plane(s, use, plane)) {
      s.residual.resize(m);
      for (size_t i = 0; i < m; ++i)
        s.residual[i] = std::abs(s.ring_v[i] - static_cast<float>(plane[0] + plane[1] * s.ring_dx[i] +
                                                                   plane[2] * s.ring_dy[i]));
      s.values.assign(s.residual.begin(), s.residual.end());
      cut = 3 * std::max(sigma, 1.4826 * median_of(s.values));
      s.values.clear();
      for (size_t i = 0; i < m; ++i) {
        use[i] = s.residual[i] <= cut;
        if (use[i]) s.values.push_back(s.residual[i]);
      }
      // The spread of the pixels that fit the plane: the ring's own noise and texture.
      ring_sigma = 1.4826 * median_of(s.values);
      fit_plane(s, use, plane);
    }
    const double noise = std::max(sigma, ring_sigma);
    // Inside the moment ellipse grown by 1 px: weights above the plane, less 2 sigma so that
    // the background's noise adds (nearly) nothing; a symmetric spot loses a symmetric rim, so
    // the centroid of a blurred dot stays unbiased. The region was taken near its background,
    // so little weight lies beyond it, and a bright neighbour's slope stays mostly outside.
    // The window is centred on the result once more (a region taken a little off-centre).
    const double t = 2 * noise;
    const double aw = e.major + 1, bw = e.minor + 1;
    const double iaw2 = 1 / (aw * aw), ibw2 = 1 / (bw * bw);
    cv::Point2d centre(e.cx, e.cy);
    bool weighed = false;
    for (int pass = 0; pass < 2; ++pass) {
      double sw = 0, swx = 0, swy = 0;
      for (int y = y0; y <= y1; ++y) {
        const uint8_t* row = img.ptr<uint8_t>(y);
        const double dy = y - e.cy, cy = y - centre.y;
        for (int x = x0; x <= x1; ++x) {
          const double cx = x - centre.x;
          const double u = cx * ca + cy * sa, w = -cx * sa + cy * ca;
          if (u * u * iaw2 + w * w * ibw2 > 1) continue;
          const double dx = x - e.cx;
          const double wt = row[x] - (plane[0] + plane[1] * dx + plane[2] * dy) - t;
          if (wt <= 0) continue;
          sw += wt;
          swx += wt * x;
          swy += wt * y;
        }
      }
      if (sw <= 0) break;
      const cv::Point2d next(swx / sw, swy / sw);
      const double moved = cv::norm(next - centre);
      centre = next;
      weighed = true;
      if (moved < 0.01) break;
    }
    if (!weighed) continue;
    // The contrast: the mean above the plane over the 3 x 3 pixels at the centre (the spot's
    // top, with a third of the noise of one pixel). The mean over the whole region would mostly
    // measure its rim, which for a small blurred dot lies near the background.
    const int ux = static_cast<int>(std::lround(centre.x)), uy = static_cast<int>(std::lround(centre.y));
    double sum_top = 0;
    int count_top = 0;
    for (int y = std::max(0, uy - 1); y <= std::min(img.rows - 1, uy + 1); ++y)
      for (int x = std::max(0, ux - 1); x <= std::min(img.cols - 1, ux + 1); ++x) {
        sum_top += img.at<uint8_t>(y, x) -
                   (plane[0] + plane[1] * (x - e.cx) + plane[2] * (y - e.cy));
        ++count_top;
      }
    if (count_top == 0) continue;
    const double contrast = sum_top / count_top;
    if (contrast < options.min_contrast * noise) continue;
    Blob b;
    b.centre = centre;
    b.area = static_cast<double>(c.region.n);
    b.axis_ratio = e.ratio;
    b.fill = e.fill;
    b.major = e.major;
    b.minor = e.minor;
    b.angle = e.angle;
    b.contrast = contrast;
    b.background = options.bright ? plane[0] : 255 - plane[0];
    b.noise = noise;
    found.push_back(b);
  }

  // One blob per dot: a branch may pass, fail and pass again as it grows (a fragment of its
  // noisy top, then the whole dot). The larger region, taken nearer the background, is kept.
  std::sort(found.begin(), found.end(), [](const Blob& a, const Blob& b) { return a.area > b.area; });
  std::vector<Blob> out;
  auto inside = [](const Blob& b, const cv::Point2d& p) {
    const double dx = p.x - b.centre.x, dy = p.y - b.centre.y;
    const double ca = std::cos(b.angle), sa = std::sin(b.angle);
    const double u = dx * ca + dy * sa, w = -dx * sa + dy * ca;
    return (u * u) / (b.major * b.major) + (w * w) / (b.minor * b.minor) <= 1;
  };
  for (const Blob& b : found) {
    bool duplicate = false;
    for (const Blob& k : out)
      if (inside(k, b.centre) || inside(b, k.centre)) {
        duplicate = true;
        break;
      }
    if (!duplicate) out.push_back(b);
  }
  return out;
}

std::vector<cv::Point2d> detect_blobs(const cv::Mat& gray, const BlobOptions& options) {
  std::vector<cv::Point2d> out;
  for (const Blob& b : detect_blob_details(gray, options)) out.push_back(b.centre);
  return out;
}

}  // namespace artrack::detect
