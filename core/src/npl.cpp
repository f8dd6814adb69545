#include "artrack/core/npl.hpp"

#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <algorithm>
#include <cmath>
#include <vector>

#include "artrack/core/absolute_orientation.hpp"
#include "artrack/core/npl_sensitivity.hpp"

#include "artrack/core/option_checks.hpp"

namespace artrack {

bool NplOptions::is_valid(std::string* why) const {
  if (!(max_linear_points >= 4))
    return detail::option_fails(why, "max_linear_points", ">= 4", max_linear_points);
  return true;
}

namespace {

// Largest spread of the LDLT pivots of K^T K for which the normal equations (with refinement)
// are used; beyond it K is solved by QR. Below 1e8 the refined normal equations keep
// noise-free coplanar sets at 5-10x their size as accurate as QR (tests/core/npl_test.cpp).
constexpr double kNormalEquationsMaxCondition = 1e8;

// Farthest-point sampling: a well-spread subset of `count` points for the linear step.
std::vector<int> spread_subset(std::span<const Vec3> object, int count) {
  const int n = static_cast<int>(object.size());
  Vec3 centroid = Vec3::Zero();
  for (const Vec3& p : object) centroid += p;
  centroid /= n;
  std::vector<double> dist(n);
  int first = 0;
  for (int i = 0; i < n; ++i) {
    dist[i] = (object[i] - centroid).squaredNorm();
    if (dist[i] > dist[first]) first = i;
  }
  std::vector<int> chosen{first};
  for (int i = 0; i < n; ++i) dist[i] = (object[i] - object[first]).squaredNorm();
  while (static_cast<int>(chosen.size()) < count) {
    const int next = static_cast<int>(std::max_element(dist.begin(), dist.end()) - dist.begin());
    chosen.push_back(next);
    for (int i = 0; i < n; ++i)
      dist[i] = std::min(dist[i], (object[i] - object[next]).squaredNorm());
  }
  std::sort(chosen.begin(), chosen.end());
  return chosen;
}

// A linearized product t_xy as a linear form in Lambda = (lambda_0 = rho, lambda_1..lambda_n):
// at most three non-zero coefficients (sec. 3.2's explicit kernel basis).
struct LinearForm {
  int index[3];
  double coeff[3];
  int size = 0;
};

// One row of K: the constraints of sec. 2.2 have at most 1 x 3 + 3 x 3 non-zeros, so K is kept
// as sparse rows.
struct SparseRow {
  int index[12];
  double value[12];
  int size = 0;
  void add(int col, double v) {
    for (int q = 0; q < size; ++q)
      if (index[q] == col) {
        value[q] += v;
        return;
      }
    index[size] = col;
    value[size++] = v;
  }
};

// The points NPL's linear step runs on: all of them, or a well-spread subset when there are
// more than the options allow (the system grows as n^3).
struct LinearStepPoints {
  std::vector<Vec3> object_sub;
  std::vector<Vec2> image_sub;
  std::span<const Vec3> object;
  std::span<const Vec2> image;
  bool subset = false;
};

void choose_linear_step_points(std::span<const Vec3> object_all, std::span<const Vec2> image_all,
                               int max_linear_points, LinearStepPoints* out) {
  out->object = object_all;
  out->image = image_all;
  const int n_all = static_cast<int>(object_all.size());
  if (n_all > max_linear_points) {
    for (int i : spread_subset(object_all, max_linear_points)) {
      out->object_sub.push_back(object_all[i]);
      out->image_sub.push_back(image_all[i]);
    }
    out->object = out->object_sub;
    out->image = out->image_sub;
    out->subset = true;
  }
}

// Conditioning: the scale that makes the depths about 1 (weak-perspective estimate: depth ~
// object spread / image spread), so that the linear systems are balanced. Not positive and
// finite when all image points coincide.
double conditioning_scale(std::span<const Vec3> object, std::span<const Vec2> image) {
  const int n = static_cast<int>(object.size());
  Vec3 obj_mean = Vec3::Zero();
  Vec2 img_mean = Vec2::Zero();
  for (int i = 0; i < n; ++i) {
    obj_mean += object[i];
    img_mean += image[i];
  }
  obj_mean /= n;
  img_mean /= n;
  double obj_spread = 0, img_spread = 0;
  for (int i = 0; i < n; ++i) {
    obj_spread += (object[i] - obj_mean).squaredNorm();
    img_spread += (image[i] - img_mean).squaredNorm();
  }
  return std::sqrt(img_spread / obj_spread);  // object units -> ~depth 1
}

// The linear form of t_xy in Lambda (kernel of eq. 8, sec. 3.2):
//   t_ii = lambda_i / p_ii,  t_jk = (lambda_j + lambda_k - b_jk rho) / (2 p_jk),
// with p_ij = p_i . p_j and b_ij = |w_i - w_j|^2 (eq. 7) in the conditioned units.
LinearForm t_form(const std::vector<Vec3>& p, std::span<const Vec3> object, double scale, int x,
                  int y) {
  LinearForm f;
  if (x == y) {
    f.index[0] = x + 1;
    f.coeff[0] = 1.0 / p[x].squaredNorm();
    f.size = 1;
  } else {
    const double inv = 1.0 / (2.0 * p[x].dot(p[y]));
    const double b = (object[x] - object[y]).squaredNorm() * scale * scale;
    f.index[0] = 0;
    f.coeff[0] = -b * inv;
    f.index[1] = x + 1;
    f.coeff[1] = inv;
    f.index[2] = y + 1;
    f.coeff[2] = inv;
    f.size = 3;
  }
  return f;
}

// The system K of the kernel step. Unknowns lambda_ab = lambda_a lambda_b, a <= b in 0..n
// (eq. 5), column col_of[a * dim + b]. With rho = 1, lambda_00 = 1 is known and moves to the
// right-hand side (the inhomogeneous form sec. 3.2 points out), so the second SVD becomes a
// linear least-squares problem (solve_kernel below).
struct KernelSystem {
  int dim = 0;   // n + 1
  int cols = 0;  // the lambda_ab
  int rows = 0;
  std::vector<int> col_of;
  std::vector<SparseRow> k_rows;
};

// The constraints t_ii t_jk = t_ij t_ik for j <= k, j, k != i (n^2 (n-1) / 2 of them, sec.
// 2.2); t_ii t_jj = t_ij^2 appears for i and for j, so it is taken once.
KernelSystem kernel_system(const std::vector<Vec3>& p, std::span<const Vec3> object,
                           double scale) {
  const int n = static_cast<int>(object.size());
  KernelSystem s;
  s.dim = n + 1;
  const int dim = s.dim;
  s.col_of.resize(dim * dim);
  for (int a = 0; a < dim; ++a)
    for (int c = a; c < dim; ++c) s.col_of[a * dim + c] = s.col_of[c * dim + a] = s.cols++;
  s.rows = n * ((n - 1) * (n - 2) / 2) + n * (n - 1) / 2;
  s.k_rows.resize(s.rows);
  int r = 0;
  auto add_product = [&](const LinearForm& f, const LinearForm& g, double sign) {
    for (int u = 0; u < f.size; ++u)
      for (int v = 0; v < g.size; ++v)
        s.k_rows[r].add(s.col_of[f.index[u] * dim + g.index[v]], sign * f.coeff[u] * g.coeff[v]);
  };
  for (int i = 0; i < n; ++i) {
    const LinearForm tii = t_form(p, object, scale, i, i);
    for (int j = 0; j < n; ++j) {
      if (j == i) continue;
      for (int k = j; k < n; ++k) {
        if (k == i) continue;
        if (j == k && j < i) continue;  // duplicate of (j, i, i)
        add_product(tii, t_form(p, object, scale, j, k), 1.0);
        add_product(t_form(p, object, scale, i, j), t_form(p, object, scale, i, k), -1.0);
        ++r;
      }
    }
  }
  return s;
}

// Solves K_z z = -k_0 (column 0 is lambda_00 = 1, moved to the right-hand side). K is
// ill-conditioned when the object is small against its distance, and the normal equations
// square that; two steps of iterative refinement on the true residual (semi-normal equations)
// recover what QR on K would give at a fraction of its cost (plain normal equations lose about
// six digits of the rotation on noise-free tags at 10x their size; QR and refinement none).
// False where the system is singular (a critical configuration).
bool solve_kernel(const KernelSystem& s, Eigen::VectorXd* z_out) {
  const std::vector<SparseRow>& k_rows = s.k_rows;
  const int rows = s.rows;
  const int m = s.cols - 1;
  Eigen::MatrixXd normal = Eigen::MatrixXd::Zero(m, m);
  Eigen::VectorXd rhs = Eigen::VectorXd::Zero(m);
  for (const SparseRow& row : k_rows) {
    double b0 = 0;
    for (int q = 0; q < row.size; ++q)
      if (row.index[q] == 0) b0 = -row.value[q];
    for (int q = 0; q < row.size; ++q) {
      const int cq = row.index[q] - 1;
      if (cq < 0) continue;
      rhs(cq) += row.value[q] * b0;
      for (int w = 0; w < row.size; ++w) {
        const int cw = row.index[w] - 1;
        if (cw >= 0) normal(cq, cw) += row.value[q] * row.value[w];
      }
    }
  }
  // Equilibrate (unit diagonal) so that the pivots measure conditioning, not units.
  const Eigen::VectorXd equilibrate = normal.diagonal().cwiseMax(1e-300).cwiseSqrt().cwiseInverse();
  normal = equilibrate.asDiagonal() * normal * equilibrate.asDiagonal();
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(normal);
  Eigen::VectorXd z = equilibrate.asDiagonal() * ldlt.solve(equilibrate.asDiagonal() * rhs);
  // When the pivots of the normal equations span more than kNormalEquationsMaxCondition the
  // refinement cannot be trusted either: solve by QR on K itself.
  const auto pivots = ldlt.vectorD().cwiseAbs();
  if (!(pivots.minCoeff() * kNormalEquationsMaxCondition > pivots.maxCoeff())) {
    Eigen::MatrixXd k_dense = Eigen::MatrixXd::Zero(rows, m);
    Eigen::VectorXd rhs_dense = Eigen::VectorXd::Zero(rows);
    for (int row = 0; row < rows; ++row)
      for (int q = 0; q < k_rows[row].size; ++q) {
        const int c = k_rows[row].index[q];
        if (c == 0)
          rhs_dense(row) = -k_rows[row].value[q];
        else
          k_dense(row, c - 1) = k_rows[row].value[q];
      }
    z = k_dense.householderQr().solve(rhs_dense);
  }
  Eigen::VectorXd correction_rhs(m);
  for (int step = 0; step < 2 && z.allFinite(); ++step) {
    correction_rhs.setZero();
    for (const SparseRow& row : k_rows) {
      double residual = 0;  // -k0 - K_z z
      for (int q = 0; q < row.size; ++q)
        residual -= row.index[q] == 0 ? row.value[q] : row.value[q] * z(row.index[q] - 1);
      for (int q = 0; q < row.size; ++q)
        if (row.index[q] > 0) correction_rhs(row.index[q] - 1) += row.value[q] * residual;
    }
    z += equilibrate.asDiagonal() * ldlt.solve(equilibrate.asDiagonal() * correction_rhs);
  }
  *z_out = std::move(z);
  return ldlt.info() == Eigen::Success && z_out->allFinite();
}

// Recovery of the camera-frame points from the kernel solution (sec. 2.2: depths from the
// t_ii), back in object units. t_ii = lambda_i / p_ii with lambda_i = lambda_0i (z index =
// column - 1). Noise can make a t_ii non-positive; lambda_ii = lambda_i^2 gives a second
// estimate, and a point with neither is left out of the absolute orientation.
void recover_points(const KernelSystem& s, const Eigen::VectorXd& z, const std::vector<Vec3>& p,
                    std::span<const Vec3> object, double scale, std::vector<double>* depths,
                    std::vector<Vec3>* cam, std::vector<Vec3>* used_object) {
  const int n = static_cast<int>(object.size());
  const int dim = s.dim;
  if (depths) depths->assign(n, 0.0);
  cam->reserve(n);
  used_object->reserve(n);
  for (int a = 1; a <= n; ++a) {
    const double pii = p[a - 1].squaredNorm();
    double tii = z(s.col_of[a] - 1) / pii;
    if (!(tii > 0)) {
      const double laa = z(s.col_of[a * dim + a] - 1);
      tii = laa > 0 ? std::sqrt(laa) / pii : 0.0;
    }
    if (!(tii > 0)) continue;
    cam->push_back(p[a - 1] * (std::sqrt(tii) / scale));  // back to object units
    if (depths) (*depths)[a - 1] = std::sqrt(tii) / scale;
    used_object->push_back(object[a - 1]);
  }
}

}  // namespace

PoseResult npl(std::span<const Vec3> object_all, std::span<const Vec2> image_all,
               const NplOptions& options) {
  CheckedPoints points;
  PoseResult result;
  result.method = Method::npl;
  result.status = check_points(object_all, image_all, &points, &result.message);
  if (!result.ok()) return result;
  return npl(points, options);
}

// The steps: the points of the linear step, conditioning, the kernel system (sec. 2.2, 3.2),
// its solve, recovery of the depths and the pose (absolute orientation, then the translation
// from the projections).
PoseResult npl(const CheckedPoints& points, const NplOptions& options) {
  const std::span<const Vec3> object_all = points.object;
  const std::span<const Vec2> image_all = points.image;
  PoseResult result;
  result.method = Method::npl;
  if (!options.is_valid()) {
    result.status = Status::invalid_input;
    result.message = "invalid NPL options";
    return result;
  }
  LinearStepPoints step;
  choose_linear_step_points(object_all, image_all, options.max_linear_points, &step);
  if (step.subset)
    result.message = "linear step used a well-spread subset of the points (see points_used)";
  const std::span<const Vec3> object = step.object;
  const std::span<const Vec2> image = step.image;
  const int n = static_cast<int>(object.size());

  const double scale = conditioning_scale(object, image);
  if (!(scale > 0) || !std::isfinite(scale)) {
    result.status = Status::degenerate;
    result.message = "all image points coincide";
    return result;
  }

  // p_i = (x_i, y_i, 1): the image points as rays.
  std::vector<Vec3> p(n);
  for (int i = 0; i < n; ++i) p[i] = Vec3(image[i].x(), image[i].y(), 1.0);
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j)
      if (!(std::abs(p[i].dot(p[j])) > 1e-12)) {
        result.status = Status::degenerate;
        result.message = "image rays are perpendicular";
        return result;
      }

  const KernelSystem system = kernel_system(p, object, scale);
  Eigen::VectorXd z;
  if (!solve_kernel(system, &z)) {
    result.status = Status::degenerate;
    result.message = "NPL second linear system is singular (critical configuration)";
    return result;
  }

  std::vector<Vec3> cam, used_object;
  recover_points(system, z, p, object, scale, options.depths, &cam, &used_object);
  if (cam.size() < 3) {
    result.status = Status::degenerate;
    result.message = "NPL recovered fewer than 3 positive depths";
    return result;
  }
  if (static_cast<int>(cam.size()) < n)
    result.message = "some points got no positive depth and were left out (see points_used)";
  const int used = static_cast<int>(cam.size());
  const AbsoluteOrientationResult ao = absolute_orientation(used_object, cam);
  if (ao.status != Status::ok) {
    result.status = ao.status;
    result.message = ao.message;
    return result;
  }
  // The depths fix the rotation well but their common scale poorly when the object is far
  // against its size (the b_ij are then small beside t_i^2). The translation is therefore
  // re-solved from the projection equations given the rotation, as NLL does (sec. 2.3); it is
  // the same in the noise-free case.
  const Mat3& rotation = ao.target_from_source.rotation;
  result.cam_from_object = Pose(rotation, translation_from_projections(rotation, object, image));
  result.status = Status::ok;
  result.points_used = used;
  if (options.assumed_noise > 0 && options.depths == nullptr) {
    std::vector<double> depths(n);
    for (int i = 0; i < n; ++i) depths[i] = (result.cam_from_object * object[i]).z();
    const NplErrorBound bound = npl_error_bound(object, image, depths, options.assumed_noise, 2.0);
    result.predicted_error = bound.total / bound.solution_norm;
  }
  finish_result(result, object_all, image_all);
  return result;
}

}  // namespace artrack
