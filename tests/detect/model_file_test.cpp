// Model files (.cao, .obj): ViSP's own models load as they are, faces come out wound
// counter-clockwise from outside, and every malformed model is refused with file, line, face.
#include "artrack/detect/model_file.hpp"

#include <gtest/gtest.h>

#include "sanitized.hpp"

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

using artrack::testing::kSanitized;

namespace {

namespace fs = std::filesystem;
using artrack::Vec3;
using artrack::detect::load_model_file;
using artrack::detect::ModelFile;

const fs::path kVispModels = "/usr/share/visp-images-data/ViSP-images/mbt";

fs::path write(const std::string& name, const std::string& text) {
  const fs::path dir = fs::path(::testing::TempDir()) / "artrack_models";
  fs::create_directories(dir);
  std::ofstream(dir / name) << text;
  return dir / name;
}

Vec3 newell_normal(const ModelFile& m, const std::vector<int>& face) {
  return artrack::detect::newell_normal(m.points, face).normalized();
}

// For a convex model every face's winding normal points away from the centroid.
void expect_outward_convex(const ModelFile& m) {
  Vec3 c = Vec3::Zero();
  for (const Vec3& p : m.points) c += p / static_cast<double>(m.points.size());
  for (size_t f = 0; f < m.faces.size(); ++f)
    EXPECT_GT(newell_normal(m, m.faces[f]).dot(m.points[m.faces[f][0]] - c), 0) << "face " << f;
}

TEST(ModelFile, VispsCubeLoadsAsItIsWithOutwardFaces) {
  if (!fs::exists(kVispModels / "cube.cao")) GTEST_SKIP() << "visp-images-data not installed";
  std::string error;
  const auto m = load_model_file((kVispModels / "cube.cao").string(), &error);
  ASSERT_TRUE(m) << error;
  EXPECT_EQ(m->points.size(), 8u);
  EXPECT_EQ(m->faces.size(), 6u);
  EXPECT_TRUE(m->lines.empty());
  EXPECT_DOUBLE_EQ(m->points[1].x(), -0.084);
  expect_outward_convex(*m);
}

TEST(ModelFile, ObjAndCaoDescribeTheSameBox) {
  const auto obj = write("box.obj",
                         "# a unit box\no box\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                         "v 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\nvn 0 0 1\n"
                         "f 1 4 3 2\nf 5 6 7 8\nf 1 2 6 5\nf 2/1 3/1 7/1 6/1\nf 3//1 4//1 8//1 7//1\n"
                         "f -8 -4 -1 -5\n");
  std::string error;
  const auto m = load_model_file(obj.string(), &error);
  ASSERT_TRUE(m) << error;
  EXPECT_EQ(m->points.size(), 8u);
  EXPECT_EQ(m->faces.size(), 6u);
  expect_outward_convex(*m);
  // The same box through .cao, included by load( ) with a placement t=[...].
  write("box.cao",
        "V1\n8\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n0\n0\n6\n"
        "4 0 3 2 1 name=bottom\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 0 4 7 3\n0\n0\n");
  const auto outer = write("outer.cao", "load(\"box.cao\", t=[10, 0, 0])\n");
  const auto placed = load_model_file(outer.string(), &error);
  ASSERT_TRUE(placed) << error;
  ASSERT_EQ(placed->points.size(), 8u);
  EXPECT_DOUBLE_EQ(placed->points[6].x(), 11.0);
  expect_outward_convex(*placed);
}

// The concave block of the issue: a plate with a tower standing on one end (an L in side
// view). Its top faces point up; the plate's top face, seen from the centroid, points "inward"
// (the centroid lies above it), which the old centroid rule got wrong.
TEST(ModelFile, AConcaveBlockKeepsItsWindingNormals) {
  // L profile in x-z (x 0..3, z 0..1 plate; x 0..1, z 1..3 tower), extruded along y 0..1.
  const auto path = write("ell.obj",
                          "v 0 0 0\nv 3 0 0\nv 3 0 1\nv 1 0 1\nv 1 0 3\nv 0 0 3\n"
                          "v 0 1 0\nv 3 1 0\nv 3 1 1\nv 1 1 1\nv 1 1 3\nv 0 1 3\n"
                          "f 1 2 3 4 5 6\n"      // front (y = 0), seen from -y: CCW
                          "f 7 12 11 10 9 8\n"   // back (y = 1)
                          "f 1 7 8 2\n"          // bottom
                          "f 2 8 9 3\n"          // plate end (x = 3)
                          "f 3 9 10 4\n"         // plate top (z = 1)
                          "f 4 10 11 5\n"        // tower side (x = 1)
                          "f 5 11 12 6\n"        // tower top (z = 3)
                          "f 6 12 7 1\n");       // left (x = 0)
  std::string error;
  const auto m = load_model_file(path.string(), &error);
  ASSERT_TRUE(m) << error;
  const Vec3 plate_top = newell_normal(*m, m->faces[4]);
  EXPECT_GT(plate_top.z(), 0.99);
  Vec3 c = Vec3::Zero();
  for (const Vec3& p : m->points) c += p / 12.0;
  EXPECT_LT(plate_top.dot(m->points[m->faces[4][0]] - c), 0) << "the centroid rule flips it";
  EXPECT_LT(newell_normal(*m, m->faces[0]).y(), -0.99);  // the front face (y = 0) looks to -y
}

TEST(ModelFile, MalformedModelsNameTheFileLineAndFace) {
  struct Case {
    std::string name, text, message;
  };
  const std::vector<Case> cases = {
      {"bent.obj", "v 0 0 0\nv 1 0 0\nv 1 1 0.5\nv 0 1 0\nf 1 2 3 4\n",
       "bent.obj:5: face 0: not planar"},
      {"flip.obj",
       "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nf 1 2 3 4\nf 1 2 5\n",
       "flip.obj:7: face 1: runs edge 0-1 the same way as"},
      {"inside_out.obj",
       "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 4 2\nf 1 3 4\nf 2 4 3\n",
       "wound clockwise seen from outside"},
      {"range.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 9\n",
       "range.obj:5: vertex index 9 out of range"},
      {"line.obj", "v 0 0 0\nv 1 0 0\nv 2 0 0\nv 0 0 1\nf 1 2 3\n", "face 0: has no area"},
      {"cyl.cao", "V1\n4\n0 0 0\n1 0 0\n0 1 0\n0 0 1\n0\n0\n1\n3 0 1 2\n1\n0 1 0.5\n",
       "cyl.cao:11: cylinders are not supported"},
      {"version.cao", "V2\n4\n", "version.cao:1: a .cao model starts with V1"},
      {"count.cao", "V1\nfour\n", "count.cao:2: the number of points: 'four' is not a count"},
      {"self.cao", "load(\"self.cao\")\n", "load( ) cycle"},
      {"model.stl", "solid x\n", "a model is a .cao (ViSP) or .obj (Wavefront) file"},
  };
  for (const Case& c : cases) {
    std::string error;
    EXPECT_FALSE(load_model_file(write(c.name, c.text).string(), &error)) << c.name;
    EXPECT_NE(error.find(c.message), std::string::npos) << c.name << ": " << error;
  }
}

// A diamond of includes (each file loading the next one many times) used 22 GB and 8 minutes
// when every copy was read and expanded anew and the point limit was checked at the end: each
// file is now read once, its copies placed, and the limit checked before each copy is made.
TEST(ModelFile, IncludesAreReadOnceAndTheLimitHoldsWhileExpanding) {
  const std::string box =
      "V1\n8\n0 0 0\n1 0 0\n1 1 0\n0 1 0\n0 0 1\n1 0 1\n1 1 1\n0 1 1\n0\n0\n6\n"
      "4 0 3 2 1\n4 4 5 6 7\n4 0 1 5 4\n4 1 2 6 5\n4 2 3 7 6\n4 0 4 7 3\n0\n0\n";
  write("d_box.cao", box);
  write("d_pair.cao", "load(\"d_box.cao\", t=[0, 0, 0])\nload(\"d_box.cao\", t=[2, 0, 0])\n");
  const auto top = write("d_top.cao",
                         "load(\"d_pair.cao\", t=[0, 0, 0])\nload(\"d_pair.cao\", t=[0, 4, 0])\n");
  std::string error;
  const auto m = load_model_file(top.string(), &error);
  ASSERT_TRUE(m) << error;
  EXPECT_EQ(m->points.size(), 32u);
  EXPECT_EQ(m->faces.size(), 24u);
  EXPECT_DOUBLE_EQ(m->points[31].x(), 2.0);  // the last box: t=[2,0,0] inside t=[0,4,0]
  EXPECT_DOUBLE_EQ(m->points[31].y(), 5.0);
  ASSERT_EQ(m->files.size(), 3u) << "each file read once";

  // Eight files, each loading the next ten times: 10^7 copies of the last one.
  for (int i = 0; i < 8; ++i) {
    std::string text;
    for (int k = 0; k < 10; ++k)
      text += i < 7 ? "load(\"bomb" + std::to_string(i + 1) + ".cao\")\n" : "";
    write("bomb" + std::to_string(i) + ".cao", i < 7 ? text : box);
  }
  const auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(load_model_file((top.parent_path() / "bomb0.cao").string(), &error, 10000));
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  EXPECT_NE(error.find("more than 10000 points with its load( ) includes"), std::string::npos)
      << error;
  EXPECT_LT(seconds, 2.0);
}

// A face's size was its largest distance between two of its points, over all pairs: 24-50 s
// for one face of 100000 points. It is now its bounding box, and a face has at most
// kMaxFacePoints points.
TEST(ModelFile, AFaceOfManyPointsIsCheckedInLinearTime) {
  auto polygon = [](int n) {
    std::ostringstream obj;
    obj << "v 0 0 5\n";  // a fourth point off the face: a model needs four
    for (int i = 0; i < n; ++i)
      obj << "v " << std::cos(2 * M_PI * i / n) << " " << std::sin(2 * M_PI * i / n) << " 0\n";
    obj << "f";
    for (int i = 0; i < n; ++i) obj << " " << i + 2;
    obj << "\n";
    return obj.str();
  };
  std::string error;
  const auto start = std::chrono::steady_clock::now();
  EXPECT_FALSE(load_model_file(write("huge_face.obj", polygon(99990)).string(), &error));
  EXPECT_NE(error.find("a face of more than 1000 points"), std::string::npos) << error;
  const auto at_limit = load_model_file(
      write("limit_face.obj", polygon(static_cast<int>(artrack::detect::kMaxFacePoints)))
          .string(),
      &error);
  ASSERT_TRUE(at_limit) << error;
  // Linear: 0.14 s in a Release build. The all-pairs measure took 24-50 s there, and a
  // sanitizer's 10-20x slows both alike, so its bound is scaled with it.
  EXPECT_LT(std::chrono::steady_clock::now() - start, std::chrono::seconds(kSanitized ? 30 : 2));
}

}  // namespace
