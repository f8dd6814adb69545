// Object models from files, for corner_object targets: ViSP's .cao format and Wavefront .obj.
//
// Faces are oriented by their winding: counter-clockwise seen from outside (the right-hand
// normal points out of the object), as .obj does and as ViSP's own models are written (its
// mbt/cube.cao loads with every normal outward). A model is checked at load:
//   - every index in range, every face of at least 3 distinct points, of non-zero area, and
//     planar (no vertex further than 1 % of the face's size, its bounding box's diagonal, from
//     its best-fit plane); at most kMaxFacePoints points a face;
//   - consistent orientation: an edge shared by two faces is run in opposite directions by
//     them (else the two faces are named); a closed model must enclose a positive volume
//     (else it is wound clockwise, inside out).
// Errors name the file, the line and the face: "cube.cao:18: face 2: not planar (...)".
//
// .cao (ViSP, "V1"): '#' starts a comment; `load("other.cao")` lines include another model
// (its points and faces appended; relative to the including file; at most 8 deep, no cycles;
// a file included several times is read and expanded once and its copies placed);
// then the counts and entries of points (x y z), 3D lines (two point indices: become model
// lines, searched as edges), faces from lines (refused), faces from points (n i1 .. in, extra
// `key=value` words such as name= are ignored), cylinders and circles (refused when present).
// .obj: `v x y z [w]`, `f a b c ...` (a, a/t, a/t/n, a//n; negative indices count from the
// end), `l a b ...` (lines); other statements (vt, vn, g, o, s, usemtl, mtllib) are ignored.
#pragma once

#include <array>
#include <optional>
#include <string>
#include <vector>

#include "artrack/core/types.hpp"

namespace artrack::detect {

struct ModelFile {
  std::vector<Vec3> points;
  std::vector<std::vector<int>> faces;  // counter-clockwise seen from outside
  std::vector<std::array<int, 2>> lines;
  std::vector<std::string> files;  // every file read: the model and its includes, once each
};

// At most this many points, faces or lines a model (a tracked object's model, not a mesh).
inline constexpr size_t kMaxModelElements = 100000;

// At most this many points a face (its checks are linear in its points; a face of 100000
// points is no tracked object's).
inline constexpr size_t kMaxFacePoints = 1000;

// `max_points` (at most kMaxModelElements) is checked while the includes are expanded: a
// model past it is refused before it is built, however it is assembled.
std::optional<ModelFile> load_model_file(const std::string& path, std::string* error,
                                         size_t max_points = kMaxModelElements);

// Newell's normal of the polygon points[face[0]], points[face[1]], ... (not normalized; its
// length is twice the area): along the winding's right-hand normal for any planar polygon,
// convex or not (where the first three points of a non-convex one may turn the other way).
Vec3 newell_normal(const std::vector<Vec3>& points, const std::vector<int>& face);

}  // namespace artrack::detect
