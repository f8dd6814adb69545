// A keyframe of a printed object, and relocalization from it: the object found again after a
// loss by matching the print's features between the last frame the image vouched for and the
// current frame, the way keyframe-based trackers recover (Vacchetti, Lepetit and Fua, "Stable
// real-time 3D tracking using online and offline information", PAMI 2004, sec. 4: keyframes
// registered at known poses, matched to the current frame when the recursive track is lost).
//
// Why: a track lost at a pan's border, behind an occluder or in a fast swing is otherwise found
// again only by the whole-frame search over the unlabeled model, which rarely finds a small
// object in clutter within its budget. The print's features say where the object went, from a
// frame whose pose the image vouched for: each keypoint is placed on its face at that pose (as
// the texture points are, texture_points.hpp), so a match is a 2D-3D correspondence and the pose
// follows from points (OI, Lu, Hager and Mjolsness 2000) in a RANSAC loop (Fischler and Bolles,
// CACM 1981). The pose so found is only a start: the edges refine it and the verdict decides,
// exactly as for a followed frame, so a relocalization is drawn only where the outline vouches.
//
// Features: ORB (Rublee, Rabaud, Konolige and Bradski, ICCV 2011), binary, rotation-aware and
// multi-scale, so a print seen a little turned or nearer still matches; Lowe's ratio test
// (IJCV 2004, sec. 7.1) keeps the matches that are distinct.
#pragma once

#include <opencv2/core.hpp>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/pose.hpp"
#include "artrack/track/texture_points.hpp"

namespace artrack::track {

struct Keyframe {
  cv::Mat frame;            // the grey frame at `pose` (shared, never written into)
  Pose pose;                // one the image vouched for
  std::vector<bool> seen;   // the faces seen at `pose`
  // The features, computed on first use (a keyframe is stored every vouched frame and used
  // only after a loss): descriptors, one row a keypoint, and the keypoints' model positions.
  bool described = false;
  cv::Mat descriptors;
  std::vector<Vec3> model;
  bool valid() const { return !frame.empty(); }
  void clear() { *this = Keyframe{}; }
};

// Stores `gray` and the pose as the target's keyframe; its features wait for use. The frame's
// buffer is shared, not copied: the caller must not write into it afterwards (the tracker
// passes the texture track's own copy of the frame, which is replaced, never changed).
void store_keyframe(Keyframe& keyframe, const cv::Mat& gray, const Pose& pose,
                    const std::vector<bool>& seen);

struct Relocalization {
  bool ok = false;
  Pose pose;
  int keypoints = 0;  // the keyframe's, placed on a face
  int matches = 0;    // that passed the ratio test
  int inliers = 0;    // of the pose
  double rms_px = 0;  // of the inliers
};

// The keyframe's features matched into `gray` and the pose they give. ok: at least
// kMinRelocInliers inliers, a share kMinRelocInlierShare of the matches, spread over the image.
Relocalization relocalize(Keyframe& keyframe, const cv::Mat& gray, const TextureFaces& model,
                          const Camera& camera);

}  // namespace artrack::track
