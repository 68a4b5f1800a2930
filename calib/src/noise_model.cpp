// The corner noise model and outlier rejection (noise_model.h; stage 8 of
// docs/calibration.md).
#include "lfsim/calib/internal/noise_model.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Cholesky>

namespace lfsim::calib {

NoiseModel::NoiseModel(bool correlated_corners) : correlated_corners_(correlated_corners) { class_sigma_.fill(1.0); }

// With every class at 1 the first solve gave a few library corners a refined
// corner's weight: on tagroom-mirrors two library tags 1.2-1.5 px off pulled
// their facets so far that the good refined tags there were the worst
// residuals and were rejected in their place.
void NoiseModel::assume_kind_ratio() {
  for (int c = 0; c < kClasses; ++c) class_sigma_[c] = c < kSizes ? 1.0 : kLibraryToRefinedSigma;
}

int NoiseModel::class_of(const TagDetection& d) {
  double s = 1e300;
  for (int k = 0; k < 4; ++k) s = std::min(s, (d.corners[k] - d.corners[(k + 1) % 4]).norm());
  int c = 0;
  while (c + 1 < kSizes && s >= kSideClassPx[c + 1]) ++c;
  return d.refined ? c : c + kSizes;
}

void NoiseModel::update_shape_scale(const std::vector<const TagDetection*>& used) {
  std::vector<double> tr;
  for (const TagDetection* d : used)
    if (d->refined) tr.push_back(d->corner_cov_unit.trace() / 8.0);
  if (tr.empty()) return;
  std::nth_element(tr.begin(), tr.begin() + tr.size() / 2, tr.end());
  if (tr[tr.size() / 2] > 0 && std::isfinite(tr[tr.size() / 2])) shape_scale_ = tr[tr.size() / 2];
}

std::optional<Mat8> NoiseModel::shape_whitening(const TagDetection& d) const {
  if (!correlated_corners_ || !d.refined) return std::nullopt;
  const Eigen::LLT<Mat8> llt(d.corner_cov_unit / shape_scale_);
  if (llt.info() != Eigen::Success) return std::nullopt;
  const Mat8 S = llt.matrixL().solve(Mat8::Identity());
  if (!S.allFinite()) return std::nullopt;
  return S;
}

double NoiseModel::whitened_sq(const TagDetection& d, const Vec8& r) const {
  if (const std::optional<Mat8> S = shape_whitening(d)) return (*S * r).squaredNorm();
  return r.squaredNorm();
}

std::array<double, 4> NoiseModel::corner_scores(const TagDetection& d, const Vec8& r) const {
  const bool shaped = correlated_corners_ && d.refined;
  std::array<double, 4> e{};
  for (int k = 0; k < 4; ++k) {
    const Vec2 rk = r.segment<2>(2 * k);
    const Mat2 C = d.corner_cov_unit.block<2, 2>(2 * k, 2 * k) / shape_scale_;
    const Eigen::LLT<Mat2> llt(C);
    e[k] = shaped && llt.info() == Eigen::Success ? llt.matrixL().solve(rk).norm() : rk.norm();
  }
  const double sigma = class_sigma_[class_of(d)];
  for (double& ek : e) ek /= sigma;
  return e;
}

void NoiseModel::estimate(const std::vector<DetectionResidual>& residuals) {
  std::array<double, kClasses> sq{};
  class_count_.fill(0);
  double all_sq = 0;
  int all_n = 0;
  for (const DetectionResidual& x : residuals) {
    const int c = class_of(*x.detection);
    const double e2 = whitened_sq(*x.detection, x.r);
    sq[c] += e2;
    all_sq += e2;
    ++class_count_[c];
    all_n += 4;
  }
  if (all_n == 0 || !(all_sq > 0)) return;
  const double pooled = std::sqrt(all_sq / all_n);
  for (int c = 0; c < kClasses; ++c)
    class_sigma_[c] = class_count_[c] >= kMinClassDetections && sq[c] > 0
                          ? std::sqrt(sq[c] / (4.0 * class_count_[c])) / pooled
                          : small_class_sigma(c, sq, pooled);
}

// A class with too few detections of its own takes the pooled sigma of its
// kind (refined or library corners, all sizes); when library corners have too
// few, the refined corners' times the ratio between the kinds
// (kLibraryToRefinedSigma), and refined corners the pooled sigma. The pooled sigma of all detections is no
// stand-in: it is the refined corners' wherever they are the many, and a few
// library detections (tags the refinement gave up on) then took a refined
// corner's weight, 10x too much, and were rejected as outliers (measured on a
// 17-view render with a Blackman-Harris filter: all 7 of them).
double NoiseModel::small_class_sigma(int c, const std::array<double, kClasses>& sq, double pooled) const {
  std::array<double, 2> kind_sq{}, kind_n{};
  for (int k = 0; k < kClasses; ++k) {
    kind_sq[k / kSizes] += sq[k];
    kind_n[k / kSizes] += class_count_[k];
  }
  const auto kind_sigma = [&](int kind) -> std::optional<double> {
    if (kind_n[kind] < kMinClassDetections || !(kind_sq[kind] > 0)) return std::nullopt;
    return std::sqrt(kind_sq[kind] / (4.0 * kind_n[kind])) / pooled;
  };
  const int kind = c / kSizes;  // 0 refined, 1 library
  if (const std::optional<double> s = kind_sigma(kind)) return *s;
  // Library corners without a kind estimate of their own: the refined
  // corners' times the ratio. Refined corners without one keep the pooled
  // sigma: a ratio would trust a few refined corners 15x more than the data
  // show, and where library corners are the many (small tags, mirror
  // images) that let two refined frame tags pull the facets by centimetres.
  if (kind == 1)
    if (const std::optional<double> s = kind_sigma(0)) return *s * kLibraryToRefinedSigma;
  return 1.0;
}

std::vector<int> NoiseModel::select_outliers(const std::vector<DetectionResidual>& residuals) const {
  struct Worst {
    int index;  // into residuals
    double score;
  };
  std::vector<double> scores;
  std::vector<Worst> worst;
  int views = 0, facets = 0;
  for (const DetectionResidual& x : residuals) {
    views = std::max(views, x.view + 1);
    if (x.detection->mirrored) facets = std::max(facets, x.detection->facet + 1);
  }
  std::vector<int> per_view(views, 0), per_facet(facets, 0);
  std::vector<bool> facet_hit(facets, false);
  const auto facet_of = [](const DetectionResidual& x) { return x.detection->mirrored ? x.detection->facet : -1; };
  for (std::size_t i = 0; i < residuals.size(); ++i) {
    if (facet_of(residuals[i]) >= 0) ++per_facet[facet_of(residuals[i])];
    double w = 0;
    for (double e : corner_scores(*residuals[i].detection, residuals[i].r)) {
      scores.push_back(e);
      w = std::max(w, e);
    }
    worst.push_back({static_cast<int>(i), w});
    ++per_view[residuals[i].view];
  }
  std::vector<int> out;
  if (scores.size() < 16) return out;
  std::nth_element(scores.begin(), scores.begin() + scores.size() / 2, scores.end());
  // Corner residual norms of isotropic Gaussian noise are Rayleigh: median = 1.1774 sigma.
  const double limit = std::max(5.0 * scores[scores.size() / 2] / 1.1774, 0.05);
  std::sort(worst.begin(), worst.end(), [](const Worst& a, const Worst& b) { return a.score > b.score; });
  for (const Worst& x : worst) {
    if (x.score <= limit || static_cast<int>(out.size()) >= static_cast<int>(worst.size()) / 10) break;
    int& left = per_view[residuals[x.index].view];
    const int f = facet_of(residuals[x.index]);
    if (left <= 1) continue;
    if (f >= 0 && (facet_hit[f] || per_facet[f] <= 1)) continue;
    out.push_back(x.index);
    --left;
    if (f >= 0) facet_hit[f] = true, --per_facet[f];
  }
  return out;
}

Json NoiseModel::to_json(double sigma_px) const {
  Json out = Json::array();
  for (int c = 0; c < kClasses; ++c) {
    const int size = c % kSizes;
    out.push_back({{"corners", c < kSizes ? "refined" : "library"},
                   {"shortest_side_px_from", kSideClassPx[size]},
                   {"shortest_side_px_to", size + 1 < kSizes ? Json(kSideClassPx[size + 1]) : Json(nullptr)},
                   {"detections", class_count_[c]},
                   {"sigma_px", class_count_[c] > 0 ? Json(class_sigma_[c] * sigma_px) : Json(nullptr)}});
  }
  return out;
}

}  // namespace lfsim::calib
