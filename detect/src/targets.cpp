#include "artrack/detect/targets.hpp"

namespace artrack::detect {

Vec3 tag_corner(double size, int k) {
  const double h = size / 2;
  static constexpr double kSigns[4][2] = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};
  return {kSigns[k][0] * h, kSigns[k][1] * h, 0.0};
}

std::vector<Vec3> chessboard_points(const TargetModel& model) {
  std::vector<Vec3> points;
  for (int r = 0; r < model.rows; ++r)
    for (int c = 0; c < model.cols; ++c)
      points.emplace_back(c * model.square, r * model.square, 0.0);
  return points;
}

std::vector<Correspondences> match_tags(const std::vector<TargetModel>& models,
                                        const std::vector<TagDetection>& detections) {
  std::vector<Correspondences> out;
  for (const TargetModel& model : models) {
    if (model.kind == TargetModel::Kind::tags) {
      Correspondences c;
      c.target = model.name;
      c.model = &model;
      for (const TagDetection& d : detections) {
        if (d.family != model.family) continue;
        for (const TagPlacement& tag : model.tags) {
          if (tag.id != d.id) continue;
          for (int k = 0; k < 4; ++k) {
            c.object.push_back(tag.target_from_tag * tag_corner(tag.size, k));
            c.image_px.push_back(d.corners[k]);
          }
          ++c.tags_seen;
        }
      }
      if (c.tags_seen > 0) out.push_back(std::move(c));
    } else if (model.kind == TargetModel::Kind::tag_family) {
      for (const TagDetection& d : detections) {
        if (d.family != model.family) continue;
        const auto it = model.sizes.find(d.id);
        const double size = it != model.sizes.end() ? it->second : model.default_size;
        if (!(size > 0)) continue;
        Correspondences c;
        c.target = model.name + "/" + std::to_string(d.id);
        c.model = &model;
        c.tag_id = d.id;
        for (int k = 0; k < 4; ++k) {
          c.object.push_back(tag_corner(size, k));
          c.image_px.push_back(d.corners[k]);
        }
        c.tags_seen = 1;
        out.push_back(std::move(c));
      }
    }
  }
  return out;
}

}  // namespace artrack::detect
