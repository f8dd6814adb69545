#include "artrack/core/nll.hpp"

#include "artrack/core/absolute_orientation.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <vector>

namespace artrack {

namespace {

// Pairs (k, l), k <= l, of the nine entries of R (row-major), as columns 0..44; column 45 is rho.
constexpr int kPairs = 45;
constexpr int kLineOiMaxIterations = 2000;
constexpr int kColumns = 46;

int pair_column(int k, int l) {
  if (k > l) std::swap(k, l);
  // Columns of row k start after the k previous rows of lengths 9, 8, ...
  return k * 9 - k * (k - 1) / 2 + (l - k);
}

using Row = Eigen::Matrix<double, 1, kColumns>;

// Adds s * u_h * w_l with u = R a, w = R b to a row: u_h w_l = sum_m,o R_hm R_lo a_m b_o.
void add_product(Row& row, double s, int h, int l, const Vec3& a, const Vec3& b) {
  for (int m = 0; m < 3; ++m)
    for (int o = 0; o < 3; ++o) row(pair_column(3 * h + m, 3 * l + o)) += s * a(m) * b(o);
}

Vec3 plane_normal(const ImageLine& line) {
  return Vec3(line.a.x(), line.a.y(), 1.0).cross(Vec3(line.b.x(), line.b.y(), 1.0)).normalized();
}

// R from the linearized solution x (rho = x(45) = 1): the 9 x 9 matrix of r_k r_l is rank one
// in exact data; its leading eigenvector is r up to sign, det(R) = 1 picks the sign.
Mat3 rotation_from_products(const Eigen::Matrix<double, kColumns, 1>& x) {
  Eigen::Matrix<double, 9, 9> products;
  for (int k = 0; k < 9; ++k)
    for (int l = 0; l < 9; ++l) products(k, l) = x(pair_column(k, l));
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 9, 9>> eigen(products);
  const double top = std::max(eigen.eigenvalues()(8), 0.0);
  const Eigen::Matrix<double, 9, 1> r = eigen.eigenvectors().col(8) * std::sqrt(top);
  Mat3 rotation;
  for (int k = 0; k < 9; ++k) rotation(k / 3, k % 3) = r(k);
  if (rotation.determinant() < 0) rotation = -rotation;
  return nearest_rotation(rotation);
}

// The rows of M (eqs. 9-11) from the object directions v_i and the projectors P_i onto the
// interpretation planes (not yet scaled).
std::vector<Row> nll_rows(const std::vector<Vec3>& v, const std::vector<Mat3>& plane) {
  const int n = static_cast<int>(v.size());
  std::vector<Row> rows;
  rows.reserve(n * (2 * n - 1) + 12);
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j) {
      // Eq. 9: v_i . v_j = (P_i R v_i) . (P_j R v_j) = sum_kl (P_i P_j)_kl u_k w_l.
      Row row = Row::Zero();
      const Mat3 s = plane[i] * plane[j];
      for (int k = 0; k < 3; ++k)
        for (int l = 0; l < 3; ++l) add_product(row, s(k, l), k, l, v[i], v[j]);
      row(kPairs) = -v[i].dot(v[j]);
      rows.push_back(row);
      if (i == j) continue;
      // Eq. 10: (R v_i) x (R v_j) = (P_i R v_i) x (P_j R v_j), three components.
      for (int e = 0; e < 3; ++e) {
        Row cross = Row::Zero();
        for (int h = 0; h < 3; ++h)
          for (int l = 0; l < 3; ++l) {
            // epsilon_ehl - sum_fg epsilon_efg P_i(f, h) P_j(g, l)
            const int f1 = (e + 1) % 3, g1 = (e + 2) % 3;
            double c = (h == f1 && l == g1) ? 1.0 : (h == g1 && l == f1) ? -1.0 : 0.0;
            c -= plane[i](f1, h) * plane[j](g1, l) - plane[i](g1, h) * plane[j](f1, l);
            if (c != 0.0) add_product(cross, c, h, l, v[i], v[j]);
          }
        rows.push_back(cross);
      }
    }
  // Eq. 11: R^T R = I and R R^T = I (6 + 6 equations).
  for (int a = 0; a < 3; ++a)
    for (int b = a; b < 3; ++b) {
      Row rtr = Row::Zero(), rrt = Row::Zero();
      for (int k = 0; k < 3; ++k) {
        rtr(pair_column(3 * k + a, 3 * k + b)) += 1.0;  // sum_k R_ka R_kb
        rrt(pair_column(3 * a + k, 3 * b + k)) += 1.0;  // sum_k R_ak R_bk
      }
      rtr(kPairs) = rrt(kPairs) = a == b ? -1.0 : 0.0;
      rows.push_back(rtr);
      rows.push_back(rrt);
    }
  return rows;
}

}  // namespace

double line_residual_rms(const Pose& cam_from_object, std::span<const ObjectLine> object,
                         std::span<const ImageLine> image) {
  if (object.empty() || object.size() != image.size()) return kNaN;
  double sum = 0;
  for (size_t i = 0; i < object.size(); ++i) {
    const Vec3 l =
        Vec3(image[i].a.x(), image[i].a.y(), 1.0).cross(Vec3(image[i].b.x(), image[i].b.y(), 1.0));
    const double norm = l.head<2>().norm();
    for (const Vec3& p : {object[i].a, object[i].b}) {
      const Vec3 q = cam_from_object * p;
      if (!(q.z() > 0)) return std::numeric_limits<double>::infinity();
      const double d = l.dot(q / q.z()) / norm;
      sum += d * d;
    }
  }
  return std::sqrt(sum / (2.0 * static_cast<double>(object.size())));
}

namespace {

// Object lines grouped by direction (up to sign).
std::vector<std::vector<int>> parallel_families(const std::vector<Vec3>& v) {
  std::vector<std::vector<int>> families;
  for (int i = 0; i < static_cast<int>(v.size()); ++i) {
    bool placed = false;
    for (auto& f : families)
      if (v[f[0]].cross(v[i]).norm() < 1e-9) {
        f.push_back(i);
        placed = true;
        break;
      }
    if (!placed) families.push_back({i});
  }
  return families;
}

// Translation for a rotation: n_i . (R p + T) = 0 for both given points of every line.
bool translation_from_planes(std::span<const ObjectLine> object, const std::vector<Vec3>& normal,
                             const Mat3& rotation, Vec3* translation) {
  Mat3 ata = Mat3::Zero();
  Vec3 atb = Vec3::Zero();
  for (size_t i = 0; i < object.size(); ++i)
    for (const Vec3& p : {object[i].a, object[i].b}) {
      ata += normal[i] * normal[i].transpose();
      atb -= normal[i] * normal[i].dot(rotation * p);
    }
  Eigen::SelfAdjointEigenSolver<Mat3> check(ata);
  if (!(check.eigenvalues()(0) > 1e-12 * check.eigenvalues()(2))) return false;
  *translation = ata.ldlt().solve(atb);
  return true;
}

// Lines in parallel families: all lines of a family lie in planes through the camera that
// share the family's camera-frame direction R v_f (their vanishing direction), the
// eigenvector of sum n_i n_i^T with the smallest eigenvalue, known up to sign. Two or more such
// directions fix R (absolute orientation of the directions, the cross product of the first two
// added); each sign choice is a candidate, its translation comes from the planes, and the one
// that puts every line point in front with the smallest line residual wins. (Not in Ansar &
// Daniilidis 2003: its linearization needs lines in general directions.)
PoseResult nll_from_families(std::span<const ObjectLine> object, std::span<const ImageLine> image,
                             const std::vector<Vec3>& v, const std::vector<Vec3>& normal,
                             const std::vector<std::vector<int>>& families) {
  std::vector<Vec3> model_dirs, camera_dirs;
  for (const auto& f : families) {
    if (f.size() < 2) continue;
    Mat3 s = Mat3::Zero();
    for (int i : f) s += normal[i] * normal[i].transpose();
    Eigen::SelfAdjointEigenSolver<Mat3> eigen(s);
    model_dirs.push_back(v[f[0]]);
    camera_dirs.push_back(eigen.eigenvectors().col(0));
  }
  const int k = static_cast<int>(model_dirs.size());
  PoseResult best;
  best.status = Status::degenerate;
  best.message = "no sign choice of the lines' vanishing directions puts them in front";
  for (int signs = 0; signs < (1 << k); ++signs) {
    Mat3 cross = Mat3::Zero();  // sum target source^T
    std::vector<Vec3> dirs(k);
    for (int f = 0; f < k; ++f) {
      dirs[f] = (signs >> f & 1 ? -1.0 : 1.0) * camera_dirs[f];
      cross += dirs[f] * model_dirs[f].transpose();
    }
    cross += dirs[0].cross(dirs[1]) * model_dirs[0].cross(model_dirs[1]).transpose();
    const Mat3 rotation = rotation_from_cross_covariance(cross);
    Vec3 t;
    if (!translation_from_planes(object, normal, rotation, &t)) continue;
    const Pose pose(rotation, t);
    const double residual = line_residual_rms(pose, object, image);
    if (std::isfinite(residual) && !(best.ok() && best.residual_rms <= residual)) {
      best.status = Status::ok;
      best.message = "";
      best.cam_from_object = pose;
      best.residual_rms = residual;
      best.points_used = static_cast<int>(object.size());
    }
  }
  return best;
}

}  // namespace

Status check_lines(std::span<const ObjectLine> object, std::span<const ImageLine> image,
                   CheckedLines* checked, const char** message) {
  checked->object = object;
  checked->image = image;
  if (object.size() != image.size()) {
    *message = "object_lines and image_lines differ in length";
    return Status::invalid_input;
  }
  const size_t n = object.size();
  if (n < 4) {
    *message = "NLL needs at least 4 lines";
    return Status::too_few;
  }
  if (n > static_cast<size_t>(kMaxNllLines)) {
    *message = "NLL takes at most 200 lines (kMaxNllLines)";
    return Status::invalid_input;
  }
  for (size_t i = 0; i < n; ++i) {
    if (!object[i].a.allFinite() || !object[i].b.allFinite() || !image[i].a.allFinite() ||
        !image[i].b.allFinite()) {
      *message = "line coordinates are not finite (NaN or inf)";
      return Status::invalid_input;
    }
    if (!((object[i].b - object[i].a).norm() > 1e-12 * (1 + object[i].a.norm()))) {
      *message = "an object line's two points coincide";
      return Status::degenerate;
    }
    if (!((image[i].b - image[i].a).norm() > 1e-12)) {
      *message = "an image line's two points coincide";
      return Status::degenerate;
    }
  }
  *message = "";
  return Status::ok;
}

PoseResult nll(std::span<const ObjectLine> object, std::span<const ImageLine> image) {
  CheckedLines lines;
  PoseResult result;
  result.method = Method::nll;
  result.status = check_lines(object, image, &lines, &result.message);
  if (!result.ok()) return result;
  return nll(lines);
}

// NLL's linear solution (sec. 2.3) on checked lines; nll() below names the method.
// Long (about 130 lines): the n = 4 and n >= 5 kernels and the translation share M and its
// columns; the parallel-family case is already its own function (nll_from_families).
static PoseResult nll_linear(const CheckedLines& lines) {
  const std::span<const ObjectLine> object = lines.object;
  const std::span<const ImageLine> image = lines.image;
  PoseResult result;
  result.method = Method::nll;
  const int n = static_cast<int>(object.size());
  std::vector<Vec3> v(n), normal(n);
  std::vector<Mat3> plane(n);
  for (int i = 0; i < n; ++i) {
    const Vec3 d = object[i].b - object[i].a;
    v[i] = d.normalized();
    normal[i] = plane_normal(image[i]);
    plane[i] =
        Mat3::Identity() - normal[i] * normal[i].transpose();  // alpha alpha^T + gamma gamma^T
  }
  // Lines all parallel leave the rotation about their direction free.
  double spread = 0;
  for (int i = 1; i < n; ++i) spread = std::max(spread, v[0].cross(v[i]).norm());
  if (spread < 1e-6) {
    result.status = Status::degenerate;
    result.message = "object lines are all parallel";
    return result;
  }

  // Lines in parallel families (a cube's or a tag board's edges): the direction equations repeat,
  // Ker(M) grows (dimension 4 for a cube) and the linearization has no unique answer.
  // Each family of two or more lines gives its camera-frame direction directly instead.
  if (const auto families = parallel_families(v); families.size() >= 2) {
    int repeated = 0;
    for (const auto& f : families) repeated += f.size() >= 2;
    if (repeated >= 2) return nll_from_families(object, image, v, normal, families);
  }

  std::vector<Row> rows = nll_rows(v, plane);
  Eigen::Matrix<double, kColumns, kColumns> mtm = Eigen::Matrix<double, kColumns, kColumns>::Zero();
  for (Row& row : rows) {
    const double norm = row.norm();
    if (norm > 0) row /= norm;
    mtm.selfadjointView<Eigen::Lower>().rankUpdate(row.transpose());
  }
  mtm = mtm.selfadjointView<Eigen::Lower>();
  Eigen::Matrix<double, kColumns, 1> x;
  if (n >= 5) {
    // The kernel of M (sec. 2.3, n >= 5) is the eigenvector of M^T M's smallest eigenvalue,
    // far below the next one: inverse iteration on a barely shifted M^T M finds it in a few
    // steps, at a fraction of a full 46 x 46 eigen-decomposition.
    const double shift = 1e-13 * mtm.trace();
    const Eigen::LDLT<Eigen::Matrix<double, kColumns, kColumns>> ldlt(
        mtm + shift * Eigen::Matrix<double, kColumns, kColumns>::Identity());
    x.setOnes();
    for (int it = 0; it < 6; ++it) {
      x = ldlt.solve(x);
      x.normalize();
    }
    if (!x.allFinite()) {
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, kColumns, kColumns>> eigen(mtm);
      x = eigen.eigenvectors().col(0);
    }
  } else {
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, kColumns, kColumns>> eigen(mtm);
    // n = 4: 40 equations, but the 12 of eq. 11 hold only 10 independent ones (R^T R and R R^T
    // share their trace, ...): M has rank 38 and Ker(M) dimension 8. With
    // x = sum lambda_a basis_a (eq. 4), the relations r_ii r_jk = r_ij r_ik are linear in the
    // 36 lambda_ab (eq. 5).
    constexpr int kN = 8;
    const Eigen::Matrix<double, kColumns, kN> basis = eigen.eigenvectors().leftCols<kN>();
    constexpr int kLambda = kN * (kN + 1) / 2;
    auto lambda_column = [](int a, int b) {
      if (a > b) std::swap(a, b);
      return a * kN - a * (a - 1) / 2 + (b - a);
    };
    Eigen::Matrix<double, kLambda, kLambda> ktk = Eigen::Matrix<double, kLambda, kLambda>::Zero();
    Eigen::Matrix<double, 1, kLambda> krow;
    for (int i = 0; i < 9; ++i)
      for (int j = 0; j < 9; ++j)
        for (int k = j; k < 9; ++k) {
          if (j == i || k == i) continue;
          if (j == k && j < i) continue;  // x_ii x_jj = x_ij^2 once
          krow.setZero();
          const int ii = pair_column(i, i), jk = pair_column(j, k), ij = pair_column(i, j),
                    ik = pair_column(i, k);
          for (int a = 0; a < kN; ++a)
            for (int b = 0; b < kN; ++b)
              krow(lambda_column(a, b)) +=
                  basis(ii, a) * basis(jk, b) - basis(ij, a) * basis(ik, b);
          const double norm = krow.norm();
          if (norm > 0) ktk += (krow / norm).transpose() * (krow / norm);
        }
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, kLambda, kLambda>> second(ktk);
    const auto lambda_bar = second.eigenvectors().col(0);
    Eigen::Matrix<double, kN, kN> lambda_products;
    for (int a = 0; a < kN; ++a)
      for (int b = 0; b < kN; ++b) lambda_products(a, b) = lambda_bar(lambda_column(a, b));
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, kN, kN>> outer(lambda_products);
    // lambda_bar is known up to sign; the rank-one factor with the largest |eigenvalue| holds.
    const int top =
        std::abs(outer.eigenvalues()(0)) > std::abs(outer.eigenvalues()(kN - 1)) ? 0 : kN - 1;
    const Eigen::Matrix<double, kN, 1> lambda =
        outer.eigenvectors().col(top) * std::sqrt(std::abs(outer.eigenvalues()(top)));
    x = basis * lambda;
  }
  if (!(std::abs(x(kPairs)) > 1e-12)) {
    result.status = Status::degenerate;
    result.message = "NLL's linear system has no solution with rho != 0 (critical configuration)";
    return result;
  }
  x /= x(kPairs);  // rho = 1
  const Mat3 rotation = rotation_from_products(x);

  // Translation: n_i . (R p + T) = 0 for both given points of every line.
  Mat3 ata = Mat3::Zero();
  Vec3 atb = Vec3::Zero();
  for (int i = 0; i < n; ++i)
    for (const Vec3& p : {object[i].a, object[i].b}) {
      ata += normal[i] * normal[i].transpose();
      atb -= normal[i] * normal[i].dot(rotation * p);
    }
  Eigen::SelfAdjointEigenSolver<Mat3> check(ata);
  if (!(check.eigenvalues()(0) > 1e-12 * check.eigenvalues()(2))) {
    result.status = Status::degenerate;
    result.message = "the lines do not fix the translation (interpretation planes share a line)";
    return result;
  }
  result.cam_from_object = Pose(rotation, ata.ldlt().solve(atb));
  result.status = Status::ok;
  result.points_used = n;
  result.residual_rms = line_residual_rms(result.cam_from_object, object, image);
  if (!std::isfinite(result.residual_rms)) {
    result.status = Status::not_converged;
    result.message = "solution places line points behind the camera";
  }
  return result;
}

PoseResult nll(const CheckedLines& lines) {
  PoseResult result = nll_linear(lines);
  result.method = Method::nll;
  return result;
}

PoseResult nll_refine(std::span<const ObjectLine> object, std::span<const ImageLine> image,
                      const Pose& initial_cam_from_object, const OiOptions& options) {
  CheckedLines lines;
  PoseResult result;
  result.method = Method::nll_oi;
  result.status = check_lines(object, image, &lines, &result.message);
  if (!result.ok()) return result;
  return nll_refine(lines, initial_cam_from_object, options);
}

PoseResult nll_refine(const CheckedLines& lines, const Pose& initial_cam_from_object,
                      const OiOptions& options) {
  const std::span<const ObjectLine> object = lines.object;
  const std::span<const ImageLine> image = lines.image;
  std::vector<Vec3> points;
  std::vector<Mat3> projectors;
  for (size_t i = 0; i < object.size(); ++i) {
    const Vec3 nrm = plane_normal(image[i]);
    const Mat3 projector = Mat3::Identity() - nrm * nrm.transpose();
    points.push_back(object[i].a);
    points.push_back(object[i].b);
    projectors.push_back(projector);
    projectors.push_back(projector);
  }
  // Plane constraints hold a point less firmly than a line of sight, and OI converges more
  // slowly with them (tens of iterations typically on Line Simulation 1 at 1 px, hundreds at
  // worst): the cap is raised accordingly.
  OiOptions line_options = options;
  line_options.max_iterations = std::max(options.max_iterations, kLineOiMaxIterations);
  PoseResult result =
      oi_refine_projectors(points, projectors, initial_cam_from_object, line_options);
  if (result.cam_from_object.is_finite()) {
    result.residual_rms = line_residual_rms(result.cam_from_object, object, image);
    if (result.ok() && !std::isfinite(result.residual_rms)) {
      result.status = Status::not_converged;
      result.message = "refined pose places line points behind the camera";
    }
  }
  result.points_used = static_cast<int>(object.size());
  result.method = Method::nll_oi;
  return result;
}

}  // namespace artrack

namespace artrack {

Eigen::Matrix<double, 46, 1> nll_solution_vector(const Mat3& rotation) {
  Eigen::Matrix<double, kColumns, 1> x;
  const Eigen::Matrix<double, 3, 3, Eigen::RowMajor> row_major = rotation;
  const Eigen::Map<const Eigen::Matrix<double, 9, 1>> r(row_major.data());
  for (int k = 0; k < 9; ++k)
    for (int l = k; l < 9; ++l) x(pair_column(k, l)) = r(k) * r(l);
  x(kPairs) = 1.0;
  return x;
}

NllSensitivity nll_sensitivity(std::span<const ObjectLine> object, std::span<const ImageLine> image,
                               double sigma, double lambda) {
  NllSensitivity out;
  const int n = static_cast<int>(object.size());
  if (n < 5 || n > kMaxNllLines || image.size() != object.size()) return out;
  std::vector<Vec3> v(n);
  for (int i = 0; i < n; ++i) v[i] = (object[i].b - object[i].a).normalized();
  // Lines in parallel families leave Ker(M) more than one-dimensional: eq. 15 does not apply.
  int repeated = 0;
  for (const auto& f : parallel_families(v)) repeated += f.size() >= 2;
  if (repeated >= 2) return out;
  auto projectors = [&](std::span<const ImageLine> lines) {
    std::vector<Mat3> plane(n);
    for (int i = 0; i < n; ++i) {
      const Vec3 nrm = plane_normal(lines[i]);
      plane[i] = Mat3::Identity() - nrm * nrm.transpose();
    }
    return plane;
  };
  // M with its rows scaled to unit norm, as nll() solves it; the perturbed M's below keep these
  // scales, so that their difference is M_e of the same system.
  const std::vector<Row> rows = nll_rows(v, projectors(image));
  const int m = static_cast<int>(rows.size());
  Eigen::MatrixXd mat(m, kColumns);
  std::vector<double> scale(m);
  for (int r = 0; r < m; ++r) {
    const double norm = rows[r].norm();
    scale[r] = norm > 0 ? 1.0 / norm : 0.0;
    mat.row(r) = rows[r] * scale[r];
  }
  const Eigen::JacobiSVD<Eigen::MatrixXd> svd(mat, Eigen::ComputeThinU | Eigen::ComputeThinV);
  const auto& sv = svd.singularValues();
  Eigen::Matrix<double, kColumns, 1> x = svd.matrixV().col(kColumns - 1);
  if (!(std::abs(x(kPairs)) > 1e-12)) return out;
  out.x = x / x(kPairs);
  // |M^+|_F over the non-kernel singular values (n >= 5: a one-dimensional kernel).
  double pinv2 = 0;
  Eigen::VectorXd inv_sv = Eigen::VectorXd::Zero(kColumns);
  for (int k = 0; k < kColumns - 1; ++k) {
    pinv2 += 1.0 / (sv(k) * sv(k));
    inv_sv(k) = 1.0 / sv(k);
  }
  const Eigen::MatrixXd pinv =
      svd.matrixV() * inv_sv.asDiagonal() * svd.matrixU().transpose();  // 46 x m
  // E|M_e|_F^2 = sigma^2 sum_k |dM/du_k|_F^2 over the 4n image coordinates (central differences).
  const double h = 1e-6;
  std::vector<ImageLine> moved(image.begin(), image.end());
  double dm2 = 0, dx2 = 0;
  Eigen::VectorXd jx(m);
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < 4; ++c) {
      double& u = c < 2 ? moved[i].a(c) : moved[i].b(c - 2);
      const double keep = u;
      u = keep + h;
      const std::vector<Row> plus = nll_rows(v, projectors(moved));
      u = keep - h;
      const std::vector<Row> minus = nll_rows(v, projectors(moved));
      u = keep;
      for (int r = 0; r < m; ++r) {
        const Row d = (plus[r] - minus[r]) * (scale[r] / (2 * h));
        dm2 += d.squaredNorm();
        jx(r) = d.dot(out.x.transpose());
      }
      dx2 += (pinv * jx).squaredNorm();
    }
  out.bound = lambda * std::sqrt(pinv2) * sigma * std::sqrt(dm2);
  out.predicted = lambda * sigma * std::sqrt(dx2) / out.x.norm();
  out.ok = std::isfinite(out.predicted) && std::isfinite(out.bound);
  return out;
}

}  // namespace artrack
