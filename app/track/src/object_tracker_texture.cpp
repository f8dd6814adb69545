// ObjectTracker, texture points (texture_points.hpp): their part of the verdict, and after it
// the points kept, placed again or seeded (object_tracker_parts.hpp for the other parts).
#include "artrack/track/object_tracker.hpp"

#include <utility>

#include "object_tracker_parts.hpp"

namespace artrack::track {

using namespace tracker_parts;  // the constants and helpers the tracker's files share

namespace {

// Texture points (texture_points.hpp): an edge pose agrees with the texture when this share of
// the texture pose's inliers lies within kTextureAgreePx of it.
constexpr double kTextureAgreeShare = 0.8;
constexpr double kTextureAgreePx = 2.0;

}  // namespace

bool ObjectTracker::uses_texture() const {
  return tracking_.texture && !model_.faces.empty() && !edges_.empty();
}

// The texture's part of the verdict: an edge pose the outline leaves uncertain is vouched for
// when the texture pose's inliers agree with it. The converse (an edge pose the outline vouched
// for made uncertain where the texture disagrees) was tried and dropped: the texture pose
// carries the error of the pose it was anchored at, and where the edges corrected that error
// both readings explained the outline alike, so it made more right frames uncertain than it
// saved wrong ones (docs/TRACKING.md, "Rules and their evidence").
void ObjectTracker::weigh_texture(const cv::Mat& gray, const std::vector<TexturePoint>& followed,
                                  const TexturePose& texture, ObjectTrack& best) const {
  // The share of the texture pose's inliers within kTextureAgreePx of a pose.
  auto agreeing = [&](const Pose& pose) {
    int near = 0;
    for (int i : texture.inliers)
      near += texture_residual_px(followed[static_cast<size_t>(i)], pose, camera_) <= kTextureAgreePx;
    return near / static_cast<double>(texture.inliers.size());
  };
  if (best.status == TargetStatus::ok) {
    const double share = agreeing(best.cam_from_target);
    if (best.uncertain && share >= kTextureAgreeShare && tracking_.texture_vouches) {
      best.uncertain = false;
      best.vouched_by_texture = true;
    }
    return;
  }
  // Where the edges gave no pose, the texture's own is kept, uncertain: the track goes on (the
  // next frame predicts from it) but is not drawn. Drawn, it was wrong more often than right
  // (docs/TRACKING.md, "Rules and their evidence"): the points carry the error of the pose they
  // were seeded at, and a frame the edges lose is one where nothing corrects it.
  ObjectTrack t;
  t.status = TargetStatus::ok;
  t.method = TrackMethod::texture_oi;
  t.cam_from_target = texture.pose;
  t.rms_px = texture.rms_px;
  t.points = static_cast<int>(texture.inliers.size());
  t.confidence = pose_evidence(gray, texture.pose).confidence;
  t.uncertain = true;
  best = std::move(t);
}

// After the verdict. A pose the image vouched for keeps the points that fit it, places them again
// and seeds new ones; a new track (found by the whole-frame search) starts afresh. Anything else
// ends the texture: the points are used one frame past a vouched pose and no further (LK's drift
// along curved print grows with each frame followed unchecked:
// TexturePoints.FollowedPointsGiveTheNextFramesPose).
void ObjectTracker::update_texture(TargetState& state, const cv::Mat& gray,
                                   const ObjectTrack& result,
                                   const std::vector<TexturePoint>& followed) const {
  TextureTrack& track = state.texture;
  if (result.status == TargetStatus::ok && !result.uncertain) {
    // A run of frames the edges vouched for, unbroken: a pose the texture vouched for continues
    // it without adding to it, a new track (the search) starts it again.
    if (result.found_by_search) track.edge_vouched_run = 0;
    if (!result.vouched_by_texture) ++track.edge_vouched_run;
    // Kept points are placed again at this pose: LK drifts along curved print (a pip's rim, a
    // logo's stroke) by a tenth to half a pixel a frame, the same way forwards and back, so
    // that a point's place would otherwise wander from where it was seeded. Placed again, it
    // carries this pose's error instead, which the edges vouched for.
    const TextureFaces faces{&model_.points, &model_.faces, &face_normals_};
    std::vector<TexturePoint> keep;
    if (!result.found_by_search) {
      for (TexturePoint p : followed)
        if (texture_residual_px(p, result.cam_from_target, camera_) <= kTextureAgreePx &&
            place_on_face(p, result.cam_from_target, state.faces_seen, faces, camera_))
          keep.push_back(p);
    }
    track.points = std::move(keep);
    seed_texture(track, gray, result.cam_from_target, state.faces_seen, faces, camera_);
    return;
  }
  track.clear();
}

bool ObjectTracker::inside_image(const Pose& pose, cv::Size size, double margin_px) const {
  for (const Vec3& p : model_.points) {
    const Vec3 q = pose * p;
    if (!(q.z() > kNearZ)) return false;
    const Vec2 u = camera_.project(q);
    if (!(u.x() >= margin_px && u.y() >= margin_px && u.x() <= size.width - 1 - margin_px &&
          u.y() <= size.height - 1 - margin_px))
      return false;
  }
  return true;
}

}  // namespace artrack::track
