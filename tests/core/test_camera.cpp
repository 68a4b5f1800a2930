// Camera model tests. Independent truths: cv::projectPoints (and its
// Jacobian) and cv::undistortPoints for the model itself, Eigen's polynomial
// solver and closed forms for the valid radius, central finite differences for
// the analytic Jacobians.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <complex>
#include <iostream>
#include <limits>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <unsupported/Eigen/Polynomials>

#include "lfsim/core/camera.h"
#include "lfsim/core/error.h"

namespace lfsim {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

struct DistortionCase {
  std::string name;
  std::array<double, 5> dist;  // k1, k2, p1, p2, k3
};

// Every set maps the whole 1280x960 image to preimages inside the valid radius.
const std::vector<DistortionCase>& distortion_cases() {
  static const std::vector<DistortionCase> cases = {
      {"none", {0, 0, 0, 0, 0}},
      {"mild_barrel", {-0.08, 0.02, 0.0005, -0.0003, 0}},
      {"strong_barrel_tangential", {-0.3, 0.1, 0.001, -0.0015, 0}},
      {"very_strong_barrel", {-0.4, 0.2, 0, 0, 0}},
      {"pincushion", {0.25, 0.05, -0.0005, 0.0008, 0}},
      {"strong_pincushion", {0.5, 0, 0, 0, 0}},
      {"with_k3", {-0.2, 0.05, 0.0003, -0.0002, -0.02}},
      {"strong_tangential", {-0.25, 0.08, 0.01, -0.008, 0}},
  };
  return cases;
}

CameraModel make_camera(const std::array<double, 5>& dist) {
  CameraModel c;
  c.width = 1280;
  c.height = 960;
  // fx != fy and an off-centre principal point catch swapped axes.
  c.fx = 1000.0;
  c.fy = 1002.5;
  c.cx = 639.3;
  c.cy = 481.7;
  c.dist = dist;
  c.Check();
  return c;
}

cv::Matx33d K_of(const CameraModel& c) {
  return cv::Matx33d(c.fx, 0, c.cx, 0, c.fy, c.cy, 0, 0, 1);
}

std::vector<double> dist_of(const CameraModel& c) {
  return std::vector<double>(c.dist.begin(), c.dist.end());
}

// Random camera-frame points whose normalised radius is at most
// 0.98 valid_radius() and that cover (and exceed) the field of view.
std::vector<Vec3> random_points(const CameraModel& c, int n, unsigned seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> ux(-1.3, 1.3), uy(-1.0, 1.0), uz(0.3, 30.0);
  const double r_max = 0.98 * c.valid_radius();
  std::vector<Vec3> pts;
  while (static_cast<int>(pts.size()) < n) {
    const double x = ux(rng), y = uy(rng), z = uz(rng);
    if (std::hypot(x, y) > r_max) continue;
    pts.emplace_back(x * z, y * z, z);
  }
  return pts;
}

std::vector<cv::Point2d> cv_project(const CameraModel& c, const std::vector<Vec3>& pts,
                                    cv::Mat* jacobian = nullptr) {
  std::vector<cv::Point3d> obj;
  for (const Vec3& p : pts) obj.emplace_back(p.x(), p.y(), p.z());
  std::vector<cv::Point2d> img;
  cv::Mat J;
  cv::projectPoints(obj, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K_of(c), dist_of(c), img,
                    jacobian ? J : cv::noArray());
  if (jacobian) *jacobian = J;
  return img;
}

// -----------------------------------------------------------------------------
// 1. project() against cv::projectPoints
// -----------------------------------------------------------------------------
TEST(Camera, ProjectMatchesOpenCv) {
  for (const DistortionCase& dc : distortion_cases()) {
    const CameraModel c = make_camera(dc.dist);
    const std::vector<Vec3> pts = random_points(c, 5000, 1);
    const std::vector<cv::Point2d> ref = cv_project(c, pts);
    double max_err = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      const std::optional<Vec2> q = c.project(pts[i]);
      ASSERT_TRUE(q) << dc.name << " point " << pts[i].transpose();
      const double err = std::hypot(q->x() - ref[i].x, q->y() - ref[i].y);
      max_err = std::max(max_err, err);
      const Vec2 qu = c.project_unchecked(pts[i]);
      EXPECT_EQ(qu, *q);
    }
    std::cout << "[project vs cv::projectPoints] " << dc.name << ": max error " << max_err
              << " px over " << pts.size() << " points\n";
    RecordProperty("project_max_err_px_" + dc.name, std::to_string(max_err));
    EXPECT_LT(max_err, 1e-6) << dc.name;
  }
}

// -----------------------------------------------------------------------------
// 2. unproject() against cv::undistortPoints
//
// cv::undistortPoints runs the fixed-point iteration x <- (xd - delta(x)) / R(x),
// by default for 5 iterations only, which is far from converged for strong
// distortion. It is given 1000 iterations here; where the fixed-point map is
// not a contraction it still may not converge, so a point counts only when
// OpenCV's own answer reprojects (through cv::projectPoints) onto the pixel to
// 1e-9 px. At least 95 % of the points must qualify. Both answers are also
// compared with the known preimage the pixel was generated from.
// -----------------------------------------------------------------------------
TEST(Camera, UnprojectMatchesOpenCv) {
  for (const DistortionCase& dc : distortion_cases()) {
    const CameraModel c = make_camera(dc.dist);
    std::vector<Vec3> pts;
    std::vector<cv::Point2d> pix;
    {
      const std::vector<Vec3> cand = random_points(c, 8000, 2);
      const std::vector<cv::Point2d> q = cv_project(c, cand);
      for (size_t i = 0; i < cand.size(); ++i) {
        if (q[i].x < -0.5 || q[i].y < -0.5 || q[i].x > c.width - 0.5 || q[i].y > c.height - 0.5)
          continue;
        pts.push_back(cand[i]);
        pix.push_back(q[i]);
      }
    }
    ASSERT_GT(pix.size(), 1000u) << dc.name;

    std::vector<cv::Point2d> cv_xy;
    cv::undistortPoints(pix, cv_xy, K_of(c), dist_of(c), cv::noArray(), cv::noArray(),
                        cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS,
                                         1000, 1e-15));
    std::vector<Vec3> cv_rays;
    for (const cv::Point2d& p : cv_xy) cv_rays.emplace_back(p.x, p.y, 1.0);
    const std::vector<cv::Point2d> cv_reproj = cv_project(c, cv_rays);

    size_t compared = 0;
    double max_vs_cv = 0, max_vs_truth = 0;
    for (size_t i = 0; i < pix.size(); ++i) {
      const std::optional<Vec3> ray = c.unproject(Vec2(pix[i].x, pix[i].y));
      ASSERT_TRUE(ray) << dc.name << " pixel " << pix[i];
      EXPECT_NEAR(ray->norm(), 1.0, 1e-15);
      const Vec2 xy = ray->head<2>() / ray->z();
      const Vec2 truth = pts[i].head<2>() / pts[i].z();
      // Differences of normalised coordinates re-expressed in pixels through K.
      const auto px_dist = [&](const Vec2& a, const Vec2& b) {
        return std::hypot(c.fx * (a.x() - b.x()), c.fy * (a.y() - b.y()));
      };
      max_vs_truth = std::max(max_vs_truth, px_dist(xy, truth));
      const double cv_residual =
          std::hypot(cv_reproj[i].x - pix[i].x, cv_reproj[i].y - pix[i].y);
      if (!(cv_residual < 1e-9)) continue;
      ++compared;
      max_vs_cv = std::max(max_vs_cv, px_dist(xy, Vec2(cv_xy[i].x, cv_xy[i].y)));
    }
    std::cout << "[unproject vs cv::undistortPoints] " << dc.name << ": max error "
              << max_vs_cv << " px (K-scaled) on " << compared << "/" << pix.size()
              << " points where OpenCV converged; vs generating point " << max_vs_truth
              << " px\n";
    RecordProperty("unproject_vs_cv_max_err_px_" + dc.name, std::to_string(max_vs_cv));
    RecordProperty("unproject_vs_truth_max_err_px_" + dc.name, std::to_string(max_vs_truth));
    EXPECT_GE(compared, pix.size() * 95 / 100) << dc.name;
    EXPECT_LT(max_vs_cv, 1e-6) << dc.name;
    EXPECT_LT(max_vs_truth, 1e-6) << dc.name;
  }
}

// -----------------------------------------------------------------------------
// 3. Round trip over a pixel grid covering the whole image, borders included
// -----------------------------------------------------------------------------
std::vector<double> grid_axis(int size, double step) {
  std::vector<double> v;
  for (double t = -0.5; t < size - 0.5; t += step) v.push_back(t);
  v.push_back(size - 0.5);
  return v;
}

TEST(Camera, RoundTripOverImageGrid) {
  for (const DistortionCase& dc : distortion_cases()) {
    const CameraModel c = make_camera(dc.dist);
    double max_err = 0;
    size_t n = 0, rejected = 0;
    for (double v : grid_axis(c.height, 2.5)) {
      for (double u : grid_axis(c.width, 2.5)) {
        const Vec2 px(u, v);
        const std::optional<Vec3> ray = c.unproject(px);
        ++n;
        if (!ray) {
          ++rejected;
          continue;
        }
        const std::optional<Vec2> q = c.project(*ray);
        ASSERT_TRUE(q) << dc.name << " pixel " << px.transpose();
        max_err = std::max(max_err, (*q - px).norm());
      }
    }
    std::cout << "[round trip project(unproject(px))] " << dc.name << ": max error " << max_err
              << " px over " << n << " pixels, " << rejected << " without preimage\n";
    RecordProperty("roundtrip_max_err_px_" + dc.name, std::to_string(max_err));
    EXPECT_EQ(rejected, 0u) << dc.name;
    EXPECT_LT(max_err, 1e-9) << dc.name;
  }
}

// Random strong distortions (|k1| <= 0.6, |p| <= 0.02, radii up to 1.5, i.e.
// 56 degrees off axis). Wherever the segment from the principal point to x
// crosses no fold of the 2D map (det J > 0 along it), distort(x) has a
// preimage on the unfolded sheet and undistort must find it. Points behind a
// fold (only possible through strong tangential terms) are excluded: their
// pixels have no preimage connected to the principal point.
TEST(Camera, UndistortConvergesForRandomStrongDistortion) {
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-1, 1);
  size_t n = 0, failed = 0;
  double max_residual = 0, max_vs_truth = 0;
  for (int cam = 0; cam < 400; ++cam) {
    CameraModel c = make_camera(
        {0.6 * u(rng), 0.3 * u(rng), 0.02 * u(rng), 0.02 * u(rng), 0.1 * u(rng)});
    const double r_max = c.valid_radius();
    for (int k = 0; k < 100; ++k) {
      const Vec2 x(1.5 * u(rng), 1.5 * u(rng));
      if (x.norm() > 0.999 * r_max) continue;
      bool unfolded = true;
      for (int i = 1; i <= 200 && unfolded; ++i) {
        Mat2 J;
        c.distort(x * (i / 200.0), &J);
        unfolded = J.determinant() > 0;
      }
      if (!unfolded) continue;
      const Vec2 xd = c.distort(x);
      const std::optional<Vec2> got = c.undistort(xd);
      ++n;
      if (!got) {
        ++failed;
        ADD_FAILURE() << "no preimage found for x = " << x.transpose();
        continue;
      }
      const Vec2 f = c.distort(*got) - xd;
      max_residual = std::max(max_residual, std::hypot(c.fx * f.x(), c.fy * f.y()));
      max_vs_truth = std::max(max_vs_truth, std::hypot(c.fx * (got->x() - x.x()),
                                                       c.fy * (got->y() - x.y())));
    }
  }
  std::cout << "[undistort random strong distortion] " << n << " points, " << failed
            << " failed, max residual " << max_residual << " px, max distance to x "
            << max_vs_truth << " px (K-scaled)\n";
  RecordProperty("undistort_random_max_residual_px", std::to_string(max_residual));
  EXPECT_GT(n, 10000u);
  EXPECT_EQ(failed, 0u);
  EXPECT_LT(max_residual, 1e-9);
  EXPECT_LT(max_vs_truth, 1e-6);
}

// Found by search: distortions for which Newton from the radial seed stalls
// and only the path-following fallback reaches the preimage (about one random
// pixel in 100 000 at these strengths). Preimages to 6 digits from that search;
// det J > 0 on the whole segment to each of them.
TEST(Camera, UndistortReachesPreimagesWhereSeededNewtonStalls) {
  struct Case {
    std::array<double, 5> dist;
    Vec2 xd, preimage;
  };
  const std::vector<Case> cases = {
      {{-0.52736906545683238, 0.19516780703461226, -0.0092040217196128534,
        -0.028097918924475655, -0.024059174347261583},
       {0.63850049858092528, 0.080653787152563328},
       {1.69662, 0.25346}},
      {{-0.55654781428375844, 0.21632859176946764, -0.0019186926476575117,
        -0.022066809938808152, -0.027769417227525395},
       {0.62072098461735636, -0.29623578709829962},
       {1.45359, -0.626641}},
      {{-0.58638696507937849, 0.27297837131230185, -0.025797200252688876,
        -0.010888100955401022, -0.043384928600168626},
       {-0.016696725433075276, 0.66338211308042849},
       {0.0123059, 1.44696}},
  };
  for (const Case& k : cases) {
    CameraModel cam = CameraModel::pinhole(1280, 960, 1000, 1000);
    cam.dist = k.dist;
    const std::optional<Vec2> got = cam.undistort(k.xd);
    ASSERT_TRUE(got) << k.xd.transpose();
    const Vec2 f = cam.distort(*got) - k.xd;
    EXPECT_LT(1000 * f.norm(), 1e-9);
    EXPECT_LT((*got - k.preimage).norm(), 1e-5) << got->transpose();
    EXPECT_LE(got->norm(), cam.valid_radius());
  }
}

TEST(Camera, UndistortIsDeterministicAndExactWithoutDistortion) {
  const CameraModel none = make_camera({0, 0, 0, 0, 0});
  const Vec2 xd(0.3125, -0.1);
  EXPECT_EQ(*none.undistort(xd), xd);
  const CameraModel strong = make_camera({-0.4, 0.2, 0.002, -0.001, 0});
  const std::optional<Vec2> a = strong.undistort(Vec2(0.55, -0.41));
  const std::optional<Vec2> b = strong.undistort(Vec2(0.55, -0.41));
  ASSERT_TRUE(a && b);
  EXPECT_EQ(*a, *b);
  EXPECT_FALSE(strong.undistort(Vec2(std::nan(""), 0.0)));
}

// -----------------------------------------------------------------------------
// 4. Jacobians against central differences and against cv::projectPoints
// -----------------------------------------------------------------------------
// Column-wise relative error |J - J_ref| / |J_ref|. A column that nearly
// vanishes (d/dk1 near the principal point) is measured against 1e-3 of the
// largest column instead, since there the difference quotient holds only
// rounding noise.
template <int C>
double column_rel_err(const Eigen::Matrix<double, 2, C>& analytic,
                      const Eigen::Matrix<double, 2, C>& reference) {
  double largest = 0;
  for (int j = 0; j < C; ++j) largest = std::max(largest, reference.col(j).norm());
  double worst = 0;
  for (int j = 0; j < C; ++j) {
    const double scale = std::max(reference.col(j).norm(), 1e-3 * largest);
    worst = std::max(worst, (analytic.col(j) - reference.col(j)).norm() / scale);
  }
  return worst;
}

CameraModel with_intrinsics(const CameraModel& c, const Eigen::Matrix<double, 9, 1>& v) {
  CameraModel out = c;
  out.fx = v[0];
  out.fy = v[1];
  out.cx = v[2];
  out.cy = v[3];
  for (int i = 0; i < 5; ++i) out.dist[i] = v[4 + i];
  return out;
}

TEST(Camera, JacobiansMatchFiniteDifferencesAndOpenCv) {
  for (const DistortionCase& dc : distortion_cases()) {
    const CameraModel c = make_camera(dc.dist);
    const std::vector<Vec3> pts = random_points(c, 300, 3);
    cv::Mat cv_jac;
    cv_project(c, pts, &cv_jac);  // columns: rvec(3) tvec(3) f(2) c(2) dist(5)
    Eigen::Matrix<double, 9, 1> intr;
    intr << c.fx, c.fy, c.cx, c.cy, c.dist[0], c.dist[1], c.dist[2], c.dist[3], c.dist[4];

    double max_dp_fd = 0, max_di_fd = 0, max_dd_fd = 0, max_dp_cv = 0, max_di_cv = 0;
    for (size_t i = 0; i < pts.size(); ++i) {
      const Vec3& p = pts[i];
      Eigen::Matrix<double, 2, 3> dq_dp;
      Eigen::Matrix<double, 2, 9> dq_dintrinsics;
      ASSERT_TRUE(c.project(p, &dq_dp, &dq_dintrinsics));

      Eigen::Matrix<double, 2, 3> fd_dp;
      const double hp = 1e-6 * p.norm();
      for (int j = 0; j < 3; ++j) {
        Vec3 a = p, b = p;
        a[j] += hp;
        b[j] -= hp;
        fd_dp.col(j) = (c.project_unchecked(a) - c.project_unchecked(b)) / (2 * hp);
      }
      // q is affine in every intrinsic (xd, yd are linear in k1, k2, p1, p2, k3),
      // so large steps carry no truncation error and little rounding.
      Eigen::Matrix<double, 2, 9> fd_di;
      for (int j = 0; j < 9; ++j) {
        const double h = j < 4 ? 1.0 : 1e-2;
        Eigen::Matrix<double, 9, 1> a = intr, b = intr;
        a[j] += h;
        b[j] -= h;
        fd_di.col(j) = (with_intrinsics(c, a).project_unchecked(p) -
                        with_intrinsics(c, b).project_unchecked(p)) /
                       (2 * h);
      }
      const Vec2 xy = p.head<2>() / p.z();
      Mat2 dd_dxy;
      c.distort(xy, &dd_dxy);
      Eigen::Matrix<double, 2, 2> fd_dd;
      for (int j = 0; j < 2; ++j) {
        Vec2 a = xy, b = xy;
        a[j] += 1e-7;
        b[j] -= 1e-7;
        fd_dd.col(j) = (c.distort(a) - c.distort(b)) / 2e-7;
      }
      max_dp_fd = std::max(max_dp_fd, column_rel_err<3>(dq_dp, fd_dp));
      max_di_fd = std::max(max_di_fd, column_rel_err<9>(dq_dintrinsics, fd_di));
      max_dd_fd = std::max(max_dd_fd, column_rel_err<2>(dd_dxy, fd_dd));

      // At rvec = tvec = 0, dq/dtvec = dq/dp and the intrinsic columns follow
      // in our order (fx, fy, cx, cy, k1, k2, p1, p2, k3).
      Eigen::Matrix<double, 2, 3> cv_dp;
      Eigen::Matrix<double, 2, 9> cv_di;
      for (int r = 0; r < 2; ++r) {
        for (int j = 0; j < 3; ++j) cv_dp(r, j) = cv_jac.at<double>(2 * i + r, 3 + j);
        for (int j = 0; j < 9; ++j) cv_di(r, j) = cv_jac.at<double>(2 * i + r, 6 + j);
      }
      max_dp_cv = std::max(max_dp_cv, column_rel_err<3>(dq_dp, cv_dp));
      max_di_cv = std::max(max_di_cv, column_rel_err<9>(dq_dintrinsics, cv_di));
    }
    std::cout << "[jacobians] " << dc.name << ": max column-relative error vs central "
              << "differences dq_dp " << max_dp_fd << ", dq_dintrinsics " << max_di_fd
              << ", d distort/dxy " << max_dd_fd << "; vs cv::projectPoints dq_dp "
              << max_dp_cv << ", dq_dintrinsics " << max_di_cv << "\n";
    RecordProperty("jac_dq_dp_fd_rel_" + dc.name, std::to_string(max_dp_fd));
    RecordProperty("jac_dq_dintrinsics_fd_rel_" + dc.name, std::to_string(max_di_fd));
    EXPECT_LT(max_dp_fd, 1e-6) << dc.name;
    EXPECT_LT(max_di_fd, 1e-6) << dc.name;
    EXPECT_LT(max_dd_fd, 1e-6) << dc.name;
    EXPECT_LT(max_dp_cv, 1e-9) << dc.name;
    EXPECT_LT(max_di_cv, 1e-9) << dc.name;
  }
}

// -----------------------------------------------------------------------------
// 5. Valid radius
// -----------------------------------------------------------------------------
double radial_slope(const std::array<double, 5>& d, double r) {
  const double s = r * r;
  return 1 + 3 * d[0] * s + 5 * d[1] * s * s + 7 * d[4] * s * s * s;
}
double radial_map(const std::array<double, 5>& d, double r) {
  const double s = r * r;
  return r * (1 + d[0] * s + d[1] * s * s + d[4] * s * s * s);
}

// Smallest positive real root of 1 + 3k1 s + 5k2 s^2 + 7k3 s^3, by Eigen's
// companion-matrix solver; sqrt of it, or infinity.
double reference_valid_radius(const std::array<double, 5>& d) {
  Eigen::Vector4d coeffs(1.0, 3 * d[0], 5 * d[1], 7 * d[4]);
  int degree = 3;
  while (degree > 0 && coeffs[degree] == 0.0) --degree;
  if (degree == 0) return kInf;
  Eigen::VectorXd poly = coeffs.head(degree + 1);
  Eigen::PolynomialSolver<double, Eigen::Dynamic> solver(poly);
  double best = kInf;
  for (int i = 0; i < solver.roots().size(); ++i) {
    const std::complex<double> z = solver.roots()[i];
    if (std::abs(z.imag()) <= 1e-9 * std::abs(z) && z.real() > 0) best = std::min(best, z.real());
  }
  return std::sqrt(best);
}

TEST(Camera, ValidRadiusMatchesPolynomialRoots) {
  const std::vector<std::array<double, 5>> sets = {
      {-0.5, 0, 0, 0, 0},        {-0.3, 0.1, 0, 0, 0},   {-0.3, 0.02, 0, 0, 0},
      {0.1, 0, 0, 0, -0.05},     {0.2, -0.3, 0, 0, 0.05}, {-0.2, 0.05, 0.01, 0, -0.02},
      {0, 0, 0, 0, -1e-6},       {0.3, 0.1, 0, 0, 0.01},  {-0.4, 0.2, 0, 0, 0},
      {0, 0, 0.01, -0.02, 0},    {-1.5, 2.0, 0, 0, -0.7}, {0.5, -0.05, 0, 0, 0.0001},
  };
  for (const auto& d : sets) {
    const CameraModel c = make_camera(d);
    const double r = c.valid_radius();
    const double ref = reference_valid_radius(d);
    std::cout << "[valid radius] k1=" << d[0] << " k2=" << d[1] << " k3=" << d[4] << ": " << r
              << " (polynomial roots: " << ref << ")";
    if (std::isfinite(r)) std::cout << ", d r_d/dr there " << radial_slope(d, r);
    std::cout << "\n";
    if (std::isinf(ref)) {
      EXPECT_TRUE(std::isinf(r));
      continue;
    }
    EXPECT_NEAR(r, ref, 1e-10 * ref);
    EXPECT_NEAR(radial_slope(d, r), 0.0, 1e-12);
    EXPECT_GT(radial_slope(d, r * (1 - 1e-9)), 0.0);
    EXPECT_LT(radial_slope(d, r * (1 + 1e-9)), 0.0);
  }
}

TEST(Camera, ValidRadiusRejectsFoldedPoints) {
  // k1 = -0.5: d r_d/dr = 1 - 1.5 r^2 vanishes at r_max = sqrt(2/3), where
  // r_d reaches its maximum r_max (1 - 0.5 r_max^2) = (2/3) sqrt(2/3).
  const std::array<double, 5> d{-0.5, 0, 0, 0, 0};
  const CameraModel c = make_camera(d);
  const double r_max = std::sqrt(2.0 / 3.0);
  const double rd_max = 2.0 / 3.0 * r_max;
  EXPECT_NEAR(c.valid_radius(), r_max, 1e-15);
  std::cout << "[valid radius k1=-0.5] r_max " << c.valid_radius() << " (closed form " << r_max
            << "), d r_d/dr at r_max " << radial_slope(d, c.valid_radius()) << "\n";
  EXPECT_NEAR(radial_slope(d, c.valid_radius()), 0.0, 1e-15);

  // A point beyond r_max folds back into the image under the raw formula, but
  // project() refuses it; just inside it is accepted.
  const Vec2 dir = Vec2(0.8, 0.6);
  const Vec3 beyond(1.3 * r_max * dir.x(), 1.3 * r_max * dir.y(), 1.0);
  const Vec2 folded = c.project_unchecked(beyond);
  EXPECT_GT(folded.x(), -0.5);
  EXPECT_LT(folded.x(), c.width - 0.5);
  EXPECT_GT(folded.y(), -0.5);
  EXPECT_LT(folded.y(), c.height - 0.5);
  EXPECT_FALSE(c.project(beyond));
  EXPECT_FALSE(c.project(Vec3(1.0001 * r_max, 0, 1)));
  EXPECT_TRUE(c.project(Vec3(0.9999 * r_max, 0, 1)));
  EXPECT_FALSE(c.project(Vec3(0.1, 0.1, 0.0)));
  EXPECT_FALSE(c.project(Vec3(0.1, 0.1, -1.0)));

  // The folded pixel has a preimage inside r_max: unproject returns that one,
  // not the point beyond.
  const std::optional<Vec3> ray = c.unproject(folded);
  ASSERT_TRUE(ray);
  EXPECT_LE(ray->head<2>().norm() / ray->z(), r_max);
  EXPECT_LT((*c.project(*ray) - folded).norm(), 1e-9);

  // Over the image: a pixel has a preimage iff its distorted normalised radius
  // is at most rd_max (the image corners lie beyond: about 0.8).
  size_t with = 0, without = 0, wrong = 0;
  double max_err = 0;
  for (double v : grid_axis(c.height, 4.0)) {
    for (double u : grid_axis(c.width, 4.0)) {
      const Vec2 xd((u - c.cx) / c.fx, (v - c.cy) / c.fy);
      const double rho = xd.norm();
      const std::optional<Vec3> r = c.unproject(Vec2(u, v));
      if (rho > rd_max * (1 + 1e-12)) {
        ++without;
        if (r) ++wrong;
      } else if (rho < rd_max * (1 - 1e-9)) {
        ++with;
        if (!r) {
          ++wrong;
          continue;
        }
        EXPECT_LE(std::hypot(r->x(), r->y()) / r->z(), r_max);
        // Radial only: the preimage radius solves r (1 - 0.5 r^2) = rho.
        const double r_pre = std::hypot(r->x(), r->y()) / r->z();
        EXPECT_NEAR(radial_map(d, r_pre), rho, 1e-14);
        max_err = std::max(max_err, (*c.project(*r) - Vec2(u, v)).norm());
      }
    }
  }
  std::cout << "[valid radius k1=-0.5] " << with << " pixels inside r_d,max (round-trip max "
            << max_err << " px), " << without << " beyond it rejected, " << wrong
            << " misclassified\n";
  EXPECT_GT(with, 1000u);
  EXPECT_GT(without, 1000u);
  EXPECT_EQ(wrong, 0u);
  EXPECT_LT(max_err, 1e-9);
  // Just beyond the maximum distorted radius: nullopt rather than a folded answer.
  EXPECT_FALSE(c.undistort(Vec2(rd_max * 1.001, 0)));
  EXPECT_FALSE(c.undistort(Vec2(0, rd_max * 1.001)));
  EXPECT_TRUE(c.undistort(Vec2(rd_max * 0.999, 0)));
}

TEST(Camera, MonotonicDistortionHasInfiniteValidRadius) {
  EXPECT_TRUE(std::isinf(make_camera({0, 0, 0, 0, 0}).valid_radius()));
  EXPECT_TRUE(std::isinf(make_camera({0.3, 0.1, 0.01, 0.01, 0.02}).valid_radius()));
  EXPECT_TRUE(std::isinf(make_camera({-0.4, 0.2, 0, 0, 0}).valid_radius()));
  // Tangential terms do not enter the definition.
  EXPECT_TRUE(std::isinf(make_camera({0, 0, 0.05, -0.05, 0}).valid_radius()));
}

// -----------------------------------------------------------------------------
// 6. Check()
// -----------------------------------------------------------------------------
TEST(Camera, CheckRejectsBadValues) {
  const CameraModel good = make_camera({-0.1, 0.01, 0, 0, 0});
  EXPECT_NO_THROW(good.Check());
  const double nan = std::nan(""), inf = kInf;
  struct Bad {
    const char* field;
    void (*apply)(CameraModel&, double);
    double value;
  };
  const std::vector<Bad> bad = {
      {"width", [](CameraModel& c, double v) { c.width = static_cast<int>(v); }, 0},
      {"height", [](CameraModel& c, double v) { c.height = static_cast<int>(v); }, -1},
      {"fx", [](CameraModel& c, double v) { c.fx = v; }, -3},
      {"fx", [](CameraModel& c, double v) { c.fx = v; }, 0},
      {"fx", [](CameraModel& c, double v) { c.fx = v; }, inf},
      {"fy", [](CameraModel& c, double v) { c.fy = v; }, nan},
      {"fy", [](CameraModel& c, double v) { c.fy = v; }, -1e-9},
      {"cx", [](CameraModel& c, double v) { c.cx = v; }, inf},
      {"cy", [](CameraModel& c, double v) { c.cy = v; }, nan},
      {"k1", [](CameraModel& c, double v) { c.dist[0] = v; }, nan},
      {"p2", [](CameraModel& c, double v) { c.dist[3] = v; }, -inf},
      {"k3", [](CameraModel& c, double v) { c.dist[4] = v; }, inf},
  };
  for (const Bad& b : bad) {
    CameraModel c = good;
    b.apply(c, b.value);
    try {
      c.Check();
      ADD_FAILURE() << "no InputError for " << b.field << " = " << b.value;
    } catch (const InputError& e) {
      const std::string msg = e.what();
      EXPECT_NE(msg.find(b.field), std::string::npos) << msg;
      EXPECT_NE(msg.find("got"), std::string::npos) << msg;
    }
  }
  CameraModel c = good;
  c.fx = -3;
  try {
    c.Check();
    ADD_FAILURE();
  } catch (const InputError& e) {
    EXPECT_STREQ(e.what(), "camera: fx must be a positive finite number, got -3");
  }
}

// -----------------------------------------------------------------------------
// 7. pinhole() and has_distortion()
// -----------------------------------------------------------------------------
TEST(Camera, PinholeCentresPrincipalPointOnPixelGrid) {
  const CameraModel c = CameraModel::pinhole(1280, 960, 1000, 1000);
  EXPECT_NO_THROW(c.Check());
  EXPECT_FALSE(c.has_distortion());
  EXPECT_EQ(c.cx, 639.5);
  EXPECT_EQ(c.cy, 479.5);
  const std::optional<Vec2> q = c.project(Vec3(0, 0, 2.5));
  ASSERT_TRUE(q);
  EXPECT_EQ(*q, Vec2(1280 / 2.0 - 0.5, 960 / 2.0 - 0.5));
  // Odd sizes: the centre is the middle pixel's centre.
  const CameraModel odd = CameraModel::pinhole(641, 481, 500, 500);
  EXPECT_EQ(*odd.project(Vec3(0, 0, 1)), Vec2(320, 240));
  const std::optional<Vec3> axis = c.unproject(Vec2(639.5, 479.5));
  ASSERT_TRUE(axis);
  EXPECT_EQ(*axis, Vec3(0, 0, 1));
  // The image spans [-0.5, W - 0.5]: its edges are at +-W/2 from the centre.
  EXPECT_NEAR(c.project(Vec3(-0.64, 0, 1))->x(), -0.5, 1e-12);
  EXPECT_NEAR(c.project(Vec3(0.64, 0, 1))->x(), 1279.5, 1e-12);
}

TEST(Camera, HasDistortion) {
  for (int i = 0; i < 5; ++i) {
    CameraModel c = CameraModel::pinhole(100, 100, 100, 100);
    EXPECT_FALSE(c.has_distortion());
    c.dist[i] = 1e-12;
    EXPECT_TRUE(c.has_distortion()) << i;
  }
}

}  // namespace
}  // namespace lfsim
