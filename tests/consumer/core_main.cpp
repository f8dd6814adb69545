// Uses artrack::core alone, as a consumer of find_package(artrack COMPONENTS core) would: a
// pose solved from five points. Prints "core consumer ok" and exits 0 when it is right.
#include <cstdio>
#include <string>
#include <vector>

#include "artrack/core/camera.hpp"
#include "artrack/core/solve.hpp"

int main() {
  using namespace artrack;
  const std::vector<Vec3> object = {{0, 0, 0}, {0.1, 0, 0}, {0, 0.1, 0}, {0, 0, 0.1}, {0.1, 0.1, 0.1}};
  const Pose truth(rotation_from_rodrigues(Vec3(0.2, -0.1, 0.05)), Vec3(0.01, -0.02, 0.6));
  std::vector<Vec2> image;
  for (const Vec3& p : object) {
    const Vec3 q = truth * p;
    image.push_back(q.head<2>() / q.z());
  }
  const PoseResult solved = solve(Method::posit_oi, object, image);
  const double t_error = (solved.cam_from_object.translation - truth.translation).norm();
  if (!solved.ok() || t_error > 1e-6) {
    std::printf("core: %s, translation error %g\n", std::string(to_string(solved.status)).c_str(), t_error);
    return 1;
  }
  std::printf("core consumer ok: %s, %d iterations\n", std::string(to_string(solved.method)).c_str(),
              solved.iterations);
  return 0;
}
