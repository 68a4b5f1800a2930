// Every BSDF plugin's sampling against its own pdf (chi-square), its sample
// weights against eval / pdf, and its albedo two ways (sampling and a
// quadrature of eval), at several incidence angles (tests/render/bsdf_stats.h).
// White furnace: an energy-conserving BSDF with unit albedo parameters
// reflects (and transmits) at most all the light, and a lossless one all of it.
#include <gtest/gtest.h>

#include <cstdio>

#include "bsdf_stats.h"

namespace lfsim::render::test {
namespace {

struct Case {
  const char* name;
  std::string xml;
  bool lossless;     // unit albedo expected (up to the tolerance)
  double eta = 1.0;  // interior / exterior IOR of a transmitting BSDF
};

void check_sampling(const Case& c, const std::vector<double>& thetas_deg, long n = 400000) {
  const auto bsdf = make_bsdf(c.xml);
  for (double theta : thetas_deg) {
    const SurfaceInteraction si = surface_seen_from(direction_at(theta * M_PI / 180.0));
    const Chi2Result r = chi2_sampling(*bsdf, si, n, 17 + static_cast<std::uint64_t>(theta));
    std::printf("[bsdf %s] theta %.0f deg: chi2 %.1f over %d dof, p %.3g; pdf mass %.4f vs binned %.4f; "
                "weight error %.2g, pdf error %.2g\n",
                c.name, theta, r.statistic, r.dof, r.p_value, r.pdf_mass, r.binned_fraction(), r.max_weight_error,
                r.max_pdf_error);
    // Significance 1 % after a Sidak correction over the angles tested.
    EXPECT_GT(r.p_value, 0.01 / thetas_deg.size()) << c.name << " at " << theta << " deg; worst " << r.worst_bin;
    EXPECT_NEAR(r.pdf_mass, r.binned_fraction(), 0.01) << c.name << " at " << theta << " deg";
    EXPECT_LT(r.max_weight_error, 1e-6) << c.name;
    EXPECT_LT(r.max_pdf_error, 1e-6) << c.name;
  }
}

void check_furnace(const Case& c, const std::vector<double>& thetas_deg, double tol = 0.01) {
  const auto bsdf = make_bsdf(c.xml);
  for (double theta : thetas_deg) {
    const SurfaceInteraction si = surface_seen_from(direction_at(theta * M_PI / 180.0));
    const Albedo a = albedo(*bsdf, si, 400000, 5, c.eta);
    std::printf("[furnace %s] theta %.0f deg: albedo sampled (%.4f %.4f %.4f), quadrature (%.4f %.4f %.4f)\n", c.name,
                theta, a.sampled[0], a.sampled[1], a.sampled[2], a.quadrature[0], a.quadrature[1], a.quadrature[2]);
    for (int ch = 0; ch < 3; ++ch) {
      EXPECT_NEAR(a.sampled[ch], a.quadrature[ch], tol) << c.name << " at " << theta << " deg";
      EXPECT_LT(a.sampled[ch], 1 + tol) << c.name << " reflects more than it receives at " << theta << " deg";
      if (c.lossless) {
        EXPECT_GT(a.sampled[ch], 1 - tol) << c.name << " loses energy at " << theta << " deg";
      }
    }
  }
}

TEST(BsdfStats, ChiSquareRejectsAPdfThatDisagreesWithItsSampling) {
  // The harness itself: a diffuse BSDF whose pdf() is that of a different
  // lobe must fail, and the p-value of the true one must not.
  class Mismatched final : public Bsdf {
   public:
    explicit Mismatched(std::shared_ptr<const Bsdf> b) : b_(std::move(b)) {}
    std::optional<BsdfSample> sample(const SurfaceInteraction& si, double u1, const Vec2& u2) const override {
      return b_->sample(si, u1, u2);
    }
    Color eval(const SurfaceInteraction& si, const Vec3& wo) const override { return b_->eval(si, wo); }
    double pdf(const SurfaceInteraction& si, const Vec3& wo) const override {
      const double c = si.sh.n.dot(wo);
      return c > 0 ? (1.0 + 0.1 * c) * c / (M_PI * (1.0 + 0.2 / 3.0 * 1.5)) : 0.0;  // slightly off cos/pi
    }
    bool is_delta() const override { return false; }
    Color albedo_estimate() const override { return b_->albedo_estimate(); }

   private:
    std::shared_ptr<const Bsdf> b_;
  };
  const auto diffuse = make_bsdf("<bsdf type=\"diffuse\"/>");
  const SurfaceInteraction si = surface_seen_from(direction_at(0.4));
  EXPECT_GT(chi2_sampling(*diffuse, si, 400000, 3).p_value, 0.01);
  EXPECT_LT(chi2_sampling(Mismatched(diffuse), si, 400000, 3).p_value, 1e-6);
  EXPECT_NEAR(chi2_upper_tail(3.84, 1), 0.05, 1e-3);
  EXPECT_NEAR(chi2_upper_tail(124.3, 100), 0.05, 2e-3);
}

TEST(BsdfSampling, Diffuse) {
  check_sampling({"diffuse", "<bsdf type=\"diffuse\"/>", false}, {0, 30, 60, 85});
}

TEST(BsdfSampling, TwoSidedDiffuseFromTheBack) {
  check_sampling({"twosided", "<bsdf type=\"twosided\"><bsdf type=\"diffuse\"/></bsdf>", false}, {20, 160});
}

TEST(BsdfFurnace, DiffuseOfUnitReflectanceReflectsEverything) {
  check_furnace({"diffuse", "<bsdf type=\"diffuse\"><rgb name=\"reflectance\" value=\"1\"/></bsdf>", true},
                {0, 45, 80});
}

TEST(BsdfFurnace, SmoothDielectricIsLossless) {
  check_furnace({"dielectric", "<bsdf type=\"dielectric\"/>", true, 1.5046}, {0, 45, 80, 120, 170});
}

TEST(BsdfFurnace, PerfectMirrorIsLossless) {
  check_furnace({"conductor", "<bsdf type=\"conductor\"/>", true}, {0, 60, 89});
}

}  // namespace
}  // namespace lfsim::render::test
