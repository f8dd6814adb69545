#include "artrack/core/npl_sensitivity.hpp"

#include <Eigen/SVD>
#include <Eigen/Cholesky>
#include <algorithm>
#include <functional>
#include <cmath>
#include <limits>
#include <vector>

namespace artrack {

namespace {

// Position of x_ij in x = (x_12 ... x_(n-1)n, x_11 ... x_nn, rho) (sec. 3.2's order).
int pair_index(int n, int i, int j) {
  if (i > j) std::swap(i, j);
  return i * n - i * (i + 1) / 2 + (j - i - 1);
}
double component(const Eigen::VectorXd& v, int n, int i, int j) {
  return i == j ? v(n * (n - 1) / 2 + i) : v(pair_index(n, i, j));
}

// M of eq. 8: rows (j, k), j < k: -2 p_jk x_jk + p_jj x_jj + p_kk x_kk - b_jk rho = 0; columns
// x_12 ... x_(n-1)n, x_11 ... x_nn, rho (the order of sec. 3.2).
Eigen::MatrixXd build_m(std::span<const Vec3> object, std::span<const Vec2> image) {
  const int n = static_cast<int>(object.size());
  const int pairs = n * (n - 1) / 2;
  Eigen::MatrixXd m = Eigen::MatrixXd::Zero(pairs, pairs + n + 1);
  int row = 0;
  for (int j = 0; j < n; ++j)
    for (int k = j + 1; k < n; ++k, ++row) {
      const Vec3 pj(image[j].x(), image[j].y(), 1.0), pk(image[k].x(), image[k].y(), 1.0);
      m(row, row) = -2 * pj.dot(pk);
      m(row, pairs + j) = pj.squaredNorm();
      m(row, pairs + k) = pk.squaredNorm();
      m(row, pairs + n) = -(object[j] - object[k]).squaredNorm();
    }
  return m;
}

}  // namespace

Eigen::VectorXd npl_solution_vector(std::span<const double> depths) {
  const int n = static_cast<int>(depths.size());
  const int pairs = n * (n - 1) / 2;
  Eigen::VectorXd x(pairs + n + 1);
  int row = 0;
  for (int j = 0; j < n; ++j)
    for (int k = j + 1; k < n; ++k) x(row++) = depths[j] * depths[k];
  for (int i = 0; i < n; ++i) x(pairs + i) = depths[i] * depths[i];
  x(pairs + n) = 1.0;
  return x;
}

namespace {

// Eqs. 17-21: the kernel part x_p of the error from |f_ij| (eq. 19), for each point the
// smallest over the triples (i, j, k).
double kernel_bound(std::span<const Vec2> image, const Eigen::VectorXd& x,
                    const std::function<double(int, int)>& f_abs) {
  const int n = static_cast<int>(image.size());
  std::vector<Vec3> p(n);
  for (int i = 0; i < n; ++i) p[i] = Vec3(image[i].x(), image[i].y(), 1.0);
  auto xij = [&](int i, int j) { return component(x, n, i, j); };
  auto pij = [&](int i, int j) { return p[i].dot(p[j]); };
  auto a = [&](int i, int j) { return xij(j, j) - xij(i, j) * pij(i, i) / pij(i, j); };
  auto b = [&](int i, int j) { return xij(i, i) - xij(i, j) * pij(j, j) / pij(i, j); };
  std::vector<double> diag(n, std::numeric_limits<double>::infinity());
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < n; ++j)
      for (int k = 0; k < n; ++k) {
        if (j == i || k == i || j == k) continue;
        const double den = a(i, j) * a(j, k) * b(i, k) + a(i, k) * b(i, j) * b(j, k);  // eq. 21
        if (!(std::abs(den) > 0)) continue;
        const double num = f_abs(i, j) * std::abs(a(j, k) * b(i, k)) +
                           f_abs(i, k) * std::abs(b(i, j) * b(j, k)) +
                           f_abs(j, k) * std::abs(b(i, j) * b(i, k));
        diag[i] = std::min(diag[i], num / std::abs(den));
      }
  double sq = 0;
  for (int i = 0; i < n; ++i) sq += diag[i] * diag[i];
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const double off = (pij(i, i) * diag[i] + pij(j, j) * diag[j]) / (2 * std::abs(pij(i, j)));
      sq += off * off;  // eq. 17
    }
  return std::sqrt(sq);
}

// The pseudoinverse of M (full row rank: M^T (M M^T)^-1).
Eigen::MatrixXd pseudoinverse(const Eigen::MatrixXd& m) {
  return m.transpose() * (m * m.transpose()).ldlt().solve(
                             Eigen::MatrixXd::Identity(m.rows(), m.rows()));
}

bool valid(std::span<const Vec3> object, std::span<const Vec2> image, std::span<const double> depths) {
  if (object.size() < 3 || image.size() != object.size() || depths.size() != object.size())
    return false;
  for (double t : depths)
    if (!(t > 0)) return false;
  return true;
}

}  // namespace

NplErrorBound npl_error_bound_exact(std::span<const Vec3> object, std::span<const Vec2> image,
                                    std::span<const double> depths,
                                    std::span<const Vec2> image_true, double lambda,
                                    NormalPart normal) {
  NplErrorBound out;
  if (!valid(object, image, depths) || image_true.size() != image.size()) return out;
  const int n = static_cast<int>(object.size());
  const Eigen::MatrixXd m = build_m(object, image);
  const Eigen::VectorXd x = npl_solution_vector(depths);
  out.solution_norm = x.norm();
  if (normal == NormalPart::frobenius || normal == NormalPart::vector_norm) {
    const Eigen::MatrixXd me = build_m(object, image_true) - m;
    out.normal = normal == NormalPart::frobenius
                     ? lambda * pseudoinverse(m).norm() * me.norm() * x.norm()  // eq. 16
                     : lambda * (pseudoinverse(m) * (me * x)).norm();
    const double c = out.normal;  // |x_n| bounds each of its components
    out.kernel = kernel_bound(image, x, [&](int i, int j) {  // eq. 19, triangle inequality
      return (2 * std::abs(component(x, n, i, j)) + std::abs(component(x, n, i, i)) +
              std::abs(component(x, n, j, j))) * c;
    });
    out.total = out.normal + out.kernel;
    return out;
  }
  // x_n = -M^+ M_e (x + x_e) ~ -M^+ M_e x, scaled by lambda for the neglected x_e (eq. 16).
  const Eigen::VectorXd xn =
      lambda * (pseudoinverse(m) * ((build_m(object, image_true) - m) * x));
  out.normal = xn.norm();
  out.kernel = kernel_bound(image, x, [&](int i, int j) {  // eq. 19 with the actual x_n
    return std::abs(2 * component(x, n, i, j) * component(xn, n, i, j) -
                    (component(x, n, i, i) * component(xn, n, j, j) + component(x, n, j, j) * component(xn, n, i, i)));
  });
  out.total = out.normal + out.kernel;
  return out;
}

NplErrorBound npl_error_bound(std::span<const Vec3> object, std::span<const Vec2> image,
                              std::span<const double> depths, double sigma, double lambda) {
  NplErrorBound out;
  if (!valid(object, image, depths) || !(sigma >= 0)) return out;
  const int n = static_cast<int>(object.size());
  const int pairs = n * (n - 1) / 2;
  const Eigen::MatrixXd m = build_m(object, image);
  const Eigen::VectorXd x = npl_solution_vector(depths);
  out.solution_norm = x.norm();
  // M_e x is linear in the image noise: row (j, k) is -2 dp_jk x_jk + dp_jj x_jj + dp_kk x_kk
  // with dp_jk = x_j dx_k + x_k dx_j + y_j dy_k + y_k dy_j. J maps the 2n noise terms to it.
  Eigen::MatrixXd jac = Eigen::MatrixXd::Zero(pairs, 2 * n);
  for (int j = 0; j < n; ++j)
    for (int k = j + 1; k < n; ++k) {
      const int r = pair_index(n, j, k);
      const double xjk = x(r), xjj = x(pairs + j), xkk = x(pairs + k);
      jac(r, 2 * j) = -2 * xjk * image[k].x() + 2 * xjj * image[j].x();
      jac(r, 2 * j + 1) = -2 * xjk * image[k].y() + 2 * xjj * image[j].y();
      jac(r, 2 * k) = -2 * xjk * image[j].x() + 2 * xkk * image[k].x();
      jac(r, 2 * k + 1) = -2 * xjk * image[j].y() + 2 * xkk * image[k].y();
    }
  // x_n ~ -M^+ J d: its components' deviations, times lambda.
  const Eigen::MatrixXd sensitivity = pseudoinverse(m) * jac;
  const Eigen::VectorXd deviation = lambda * sigma * sensitivity.rowwise().norm();
  out.normal = deviation.norm();
  out.kernel = kernel_bound(image, x, [&](int i, int j) {  // eq. 19, triangle inequality
    return 2 * std::abs(component(x, n, i, j)) * component(deviation, n, i, j) +
           std::abs(component(x, n, i, i)) * component(deviation, n, j, j) +
           std::abs(component(x, n, j, j)) * component(deviation, n, i, i);
  });
  out.total = out.normal + out.kernel;
  return out;
}

}  // namespace artrack
