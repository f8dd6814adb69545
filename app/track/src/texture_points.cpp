#include "artrack/track/texture_points.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <opencv2/imgproc.hpp>
#include <opencv2/video/tracking.hpp>

#include "artrack/core/oi.hpp"

namespace artrack::track {

namespace {

// Lucas-Kanade: a 21 x 21 window over 4 pyramid levels (OpenCV's defaults, and ViSP's KLT
// tracker's: 3 levels of a 5 x 5 window blur too little to follow a fast swing).
constexpr int kWindow = 21;
constexpr int kLevels = 3;
// The backward track must return within this of its start (pixels): a point whose window held
// the outline, an occluder's edge or a specular change drifts and does not come back.
constexpr float kMaxForwardBackwardPx = 0.7f;
// Points a target carries, and the least distance between two (pixels).
constexpr int kMaxTexturePoints = 80;
constexpr double kMinPointDistancePx = 8;
// New points are sought only when fewer than this share of kMaxTexturePoints are left.
constexpr double kReseedShare = 0.75;
// Shi-Tomasi quality: a corner's smaller eigenvalue at least this share of the frame region's
// strongest (OpenCV's qualityLevel); and, absolute, LK's own minimum eigenvalue (per pixel of the
// window, grey levels in 0..1 squared) under which a window has no texture to follow.
constexpr double kCornerQuality = 0.02;
constexpr double kMinEigen = 1e-3;
// How far inside the object's outline a point's window must lie, and inside the image.
constexpr int kFaceMarginPx = kWindow / 2 + 1;
constexpr int kBorderMarginPx = kWindow / 2 + 2;
// A texture pose: points within kTextureInlierPx of their projection count; at least
// kMinInliers of them, kMinInlierShare of the followed points, and spread: the smaller principal
// deviation of the inliers' image positions at least kMinSpreadPx (a cluster or a row of points
// fixes a pose badly about one axis).
constexpr double kTextureInlierPx = 1.5;
constexpr int kMinInliers = 10;
constexpr double kMinInlierShare = 0.6;
constexpr double kMinSpreadPx = 10;
constexpr double kNearZ = 1e-6;

cv::Rect bounding_rect(const std::vector<cv::Point2f>& pts, int grow, cv::Size size) {
  float x0 = std::numeric_limits<float>::max(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const auto& p : pts) {
    x0 = std::min(x0, p.x), y0 = std::min(y0, p.y), x1 = std::max(x1, p.x), y1 = std::max(y1, p.y);
  }
  const cv::Rect r(cv::Point(static_cast<int>(std::floor(x0)) - grow, static_cast<int>(std::floor(y0)) - grow),
                   cv::Point(static_cast<int>(std::ceil(x1)) + grow + 1, static_cast<int>(std::ceil(y1)) + grow + 1));
  return r & cv::Rect(0, 0, size.width, size.height);
}

}  // namespace

double texture_residual_px(const TexturePoint& p, const Pose& pose, const Camera& camera) {
  const Vec3 q = pose * p.model;
  if (!(q.z() > kNearZ)) return std::numeric_limits<double>::infinity();
  const Vec2 u = camera.project(q);
  return std::hypot(u.x() - p.image.x, u.y() - p.image.y);
}

double smaller_spread_px(const std::vector<cv::Point2f>& points) {
  if (points.empty()) return 0;
  // The image covariance's smaller eigenvalue.
  double mx = 0, my = 0;
  for (const auto& p : points) mx += p.x, my += p.y;
  mx /= static_cast<double>(points.size()), my /= static_cast<double>(points.size());
  double sxx = 0, syy = 0, sxy = 0;
  for (const auto& p : points) {
    const double dx = p.x - mx, dy = p.y - my;
    sxx += dx * dx, syy += dy * dy, sxy += dx * dy;
  }
  const double n = static_cast<double>(points.size());
  sxx /= n, syy /= n, sxy /= n;
  const double smaller = 0.5 * (sxx + syy) - std::sqrt(0.25 * (sxx - syy) * (sxx - syy) + sxy * sxy);
  return std::sqrt(std::max(0.0, smaller));
}

std::vector<TexturePoint> follow_texture(const TextureTrack& track, const cv::Mat& gray) {
  std::vector<TexturePoint> kept;
  if (track.points.empty() || track.frame.empty() || track.frame.size() != gray.size() ||
      track.frame.type() != gray.type())
    return kept;
  std::vector<cv::Point2f> before;
  for (const auto& p : track.points) before.push_back(p.image);
  // Both frames cut to the same region (the points' box, grown by how far a point may move in a
  // frame and the pyramid's window at its top level): LK then builds pyramids of that region
  // only. Coordinates are the region's.
  const int reach = kWindow * (1 << kLevels);
  const cv::Rect region = bounding_rect(before, reach, gray.size());
  if (region.width < kWindow || region.height < kWindow) return kept;
  const cv::Mat a = track.frame(region), b = gray(region);
  const cv::Point2f origin(static_cast<float>(region.x), static_cast<float>(region.y));
  for (auto& p : before) p -= origin;
  std::vector<cv::Point2f> after, back;
  std::vector<unsigned char> ok, ok_back;
  std::vector<float> error;
  const cv::TermCriteria stop(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 30, 0.01);
  cv::calcOpticalFlowPyrLK(a, b, before, after, ok, error, cv::Size(kWindow, kWindow), kLevels, stop,
                           0, kMinEigen);
  cv::calcOpticalFlowPyrLK(b, a, after, back, ok_back, error, cv::Size(kWindow, kWindow), kLevels, stop,
                           0, kMinEigen);
  for (size_t i = 0; i < before.size(); ++i) {
    if (!ok[i] || !ok_back[i]) continue;
    const cv::Point2f d = back[i] - before[i];
    if (!(d.x * d.x + d.y * d.y <= kMaxForwardBackwardPx * kMaxForwardBackwardPx)) continue;
    const cv::Point2f at = after[i] + origin;
    const float m = static_cast<float>(kBorderMarginPx);
    if (!(at.x >= m && at.y >= m && at.x < static_cast<float>(gray.cols) - m &&
          at.y < static_cast<float>(gray.rows) - m))
      continue;
    TexturePoint p = track.points[i];
    p.image = at;
    kept.push_back(p);
  }
  return kept;
}

TexturePose pose_from_texture(const std::vector<TexturePoint>& followed, const Pose& start,
                              const Camera& camera) {
  TexturePose r;
  r.followed = static_cast<int>(followed.size());
  if (r.followed < kMinInliers) return r;
  std::vector<int> use(followed.size());
  for (size_t i = 0; i < use.size(); ++i) use[i] = static_cast<int>(i);
  Pose pose = start;
  OiOptions options;
  // Points dropped: first all beyond four times the inlier distance from the start (a fast
  // move puts the prediction a few pixels off, never tens), then the worst one at a time.
  for (int round = 0; round < 64; ++round) {
    std::vector<Vec3> object;
    std::vector<Vec2> image;
    for (int i : use) {
      object.push_back(followed[static_cast<size_t>(i)].model);
      image.push_back(camera.normalized_from_pixel(
          Vec2(followed[static_cast<size_t>(i)].image.x, followed[static_cast<size_t>(i)].image.y)));
    }
    if (static_cast<int>(use.size()) < kMinInliers) return r;
    const PoseResult fit = oi_refine(object, image, pose, options);
    if (!fit.cam_from_object.is_finite() ||
        !(fit.status == Status::ok || fit.status == Status::not_converged))
      return r;
    pose = fit.cam_from_object;
    size_t worst = 0;
    double worst_px = -1, ss = 0;
    for (size_t k = 0; k < use.size(); ++k) {
      const double d = texture_residual_px(followed[static_cast<size_t>(use[k])], pose, camera);
      ss += d * d;
      if (d > worst_px) worst_px = d, worst = k;
    }
    if (worst_px <= kTextureInlierPx) {
      r.rms_px = std::sqrt(ss / static_cast<double>(use.size()));
      break;
    }
    use.erase(use.begin() + static_cast<long>(worst));
  }
  if (!(r.rms_px > 0 || r.rms_px == 0) || static_cast<int>(use.size()) < kMinInliers) return r;
  std::vector<cv::Point2f> at;
  for (int i : use) at.push_back(followed[static_cast<size_t>(i)].image);
  r.pose = pose;
  r.inliers = use;
  r.ok = static_cast<double>(use.size()) >= kMinInlierShare * r.followed &&
         smaller_spread_px(at) >= kMinSpreadPx;
  return r;
}

bool place_on_face(TexturePoint& point, const Pose& pose, const std::vector<bool>& seen,
                   const TextureFaces& model, const Camera& camera) {
  const auto& points = *model.points;
  const auto& faces = *model.faces;
  const auto& normals = *model.normals;
  const Mat3 rt = pose.rotation.transpose();
  const Vec2 n = camera.normalized_from_pixel(Vec2(point.image.x, point.image.y));
  const Vec3 ray(n.x(), n.y(), 1);
  // The nearest seen face the line of sight meets inside its polygon.
  double best_depth = std::numeric_limits<double>::infinity();
  int best_face = -1;
  Vec3 best_model = Vec3::Zero();
  for (size_t f = 0; f < faces.size(); ++f) {
    if (f >= seen.size() || !seen[f] || faces[f].size() < 3) continue;
    const Vec3 nc = pose.rotation * normals[f];
    const Vec3 ac = pose * points[static_cast<size_t>(faces[f][0])];
    const double denom = nc.dot(ray);
    if (std::abs(denom) < 1e-9) continue;
    const double s = nc.dot(ac) / denom;
    if (!(s > kNearZ) || s >= best_depth) continue;
    const Vec3 x = rt * (s * ray - pose.translation);  // model frame, on the face's plane
    // Inside the polygon: crossings of a ray in the plane's own 2-D frame.
    const Vec3 nf = normals[f];
    const Vec3 u = (std::abs(nf.x()) < 0.9 ? Vec3::UnitX() : Vec3::UnitY()).cross(nf).normalized();
    const Vec3 v = nf.cross(u);
    const auto& face = faces[f];
    bool inside = false;
    for (size_t i = 0, j = face.size() - 1; i < face.size(); j = i++) {
      const Vec3& pi = points[static_cast<size_t>(face[i])];
      const Vec3& pj = points[static_cast<size_t>(face[j])];
      const double xi = (pi - x).dot(u), yi = (pi - x).dot(v);
      const double xj = (pj - x).dot(u), yj = (pj - x).dot(v);
      if ((yi > 0) != (yj > 0) && 0 < (xj - xi) * (0 - yi) / (yj - yi) + xi) inside = !inside;
    }
    if (!inside) continue;
    best_depth = s;
    best_face = static_cast<int>(f);
    best_model = x;
  }
  if (best_face < 0) return false;
  point.model = best_model;
  point.face = best_face;
  return true;
}

std::vector<std::vector<cv::Point>> seen_face_polygons(const Pose& pose, const std::vector<bool>& seen,
                                                       const TextureFaces& model, const Camera& camera,
                                                       std::vector<cv::Point2f>* projected) {
  const auto& points = *model.points;
  const auto& faces = *model.faces;
  std::vector<std::vector<cv::Point>> polygons;
  for (size_t f = 0; f < faces.size(); ++f) {
    if (f >= seen.size() || !seen[f]) continue;
    std::vector<cv::Point> poly;
    std::vector<cv::Point2f> unrounded;
    bool front = true;
    for (int i : faces[f]) {
      const Vec3 q = pose * points[static_cast<size_t>(i)];
      if (!(q.z() > kNearZ)) {
        front = false;
        break;
      }
      const Vec2 u = camera.project(q);
      if (!u.allFinite() || std::abs(u.x()) > 1e6 || std::abs(u.y()) > 1e6) {
        front = false;
        break;
      }
      poly.emplace_back(cvRound(u.x()), cvRound(u.y()));
      unrounded.emplace_back(static_cast<float>(u.x()), static_cast<float>(u.y()));
    }
    if (front && poly.size() >= 3) {
      polygons.push_back(std::move(poly));
      if (projected) projected->insert(projected->end(), unrounded.begin(), unrounded.end());
    }
  }
  return polygons;
}

cv::Mat face_mask(cv::Size size, std::vector<std::vector<cv::Point>> polygons, cv::Point origin,
                  int margin_px) {
  cv::Mat mask = cv::Mat::zeros(size, CV_8U);
  for (auto& poly : polygons)
    for (auto& p : poly) p -= origin;
  cv::fillPoly(mask, polygons, cv::Scalar(255));
  cv::erode(mask, mask, cv::getStructuringElement(cv::MORPH_RECT, cv::Size(2 * margin_px + 1, 2 * margin_px + 1)));
  return mask;
}

void seed_texture(TextureTrack& track, const cv::Mat& gray, const Pose& pose,
                  const std::vector<bool>& seen, const TextureFaces& model, const Camera& camera) {
  track.frame = gray.clone();
  if (static_cast<double>(track.points.size()) >= kReseedShare * kMaxTexturePoints) return;
  // The seen faces' projections, filled, then shrunk by the margin: the mask of where a
  // window lies on the object.
  std::vector<cv::Point2f> all;
  const std::vector<std::vector<cv::Point>> polygons = seen_face_polygons(pose, seen, model, camera, &all);
  if (polygons.empty()) return;
  const cv::Rect region = bounding_rect(all, 0, gray.size()) &
                          cv::Rect(kBorderMarginPx, kBorderMarginPx, gray.cols - 2 * kBorderMarginPx,
                                   gray.rows - 2 * kBorderMarginPx);
  if (region.width < kWindow || region.height < kWindow) return;
  cv::Mat mask = face_mask(region.size(), polygons, region.tl(), kFaceMarginPx);
  for (const auto& p : track.points) {
    const cv::Point c(cvRound(p.image.x) - region.x, cvRound(p.image.y) - region.y);
    cv::circle(mask, c, static_cast<int>(kMinPointDistancePx), cv::Scalar(0), cv::FILLED);
  }
  const int wanted = kMaxTexturePoints - static_cast<int>(track.points.size());
  std::vector<cv::Point2f> corners;
  cv::goodFeaturesToTrack(gray(region), corners, wanted, kCornerQuality, kMinPointDistancePx, mask, 3);
  if (corners.empty()) return;
  cv::cornerSubPix(gray(region), corners, cv::Size(3, 3), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 10, 0.03));
  for (const auto& c : corners) {
    const cv::Point2f at = c + cv::Point2f(static_cast<float>(region.x), static_cast<float>(region.y));
    TexturePoint p{Vec3::Zero(), at, -1};
    if (!place_on_face(p, pose, seen, model, camera)) continue;
    track.points.push_back(p);
  }
}

}  // namespace artrack::track
