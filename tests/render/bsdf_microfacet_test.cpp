// Microfacet distributions and the rough BSDFs built on them (roughconductor,
// roughdielectric), against independently derived truths:
//  - the distributions: projected microfacet area ∫ D(m) cos(theta_m) dm = 1
//    and the visible-normal normalisation ∫ G1(wi, m) max(0, wi·m) D(m) dm
//    = cos(theta_i) (which ties Smith's Lambda to D), by quadrature; and
//    chi-square tests of sample() against pdf();
//  - the BSDFs: chi-square of sampling against pdf at several incidence
//    angles (grazing and, for roughdielectric, from inside), sample weight ==
//    eval / pdf, albedo by sampling against a quadrature of eval (harness in
//    bsdf_stats.h), white furnace, and the limit of small roughness, where
//    the reflected energy must approach the Fresnel reflectance of the
//    smooth interface (computed here from the Fresnel equations in complex
//    arithmetic, independently of the renderer's fresnel_* functions).
#include <gtest/gtest.h>

#include <cmath>
#include <complex>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include "lfsim/render/internal/microfacet.h"
#include "bsdf_stats.h"
#include "lfsim/render/warp.h"

namespace lfsim::render::test {
namespace {

constexpr double kDeg = M_PI / 180.0;

// ---- Independent Fresnel reflectances ------------------------------------

// Unpolarised reflectance of an interface to a medium of complex relative
// IOR n, from the Fresnel equations: cos_t = sqrt(1 - sin^2 / n^2) (complex),
// r_s = (cos_i - n cos_t) / (cos_i + n cos_t), r_p = (n cos_i - cos_t) / (n cos_i + cos_t).
double fresnel_complex(double cos_i, std::complex<double> n) {
  const double s2 = 1 - cos_i * cos_i;
  std::complex<double> ct = std::sqrt(1.0 - s2 / (n * n));
  if (ct.imag() < 0) ct = -ct;  // the decaying branch (the same |r| either way for a real n)
  const std::complex<double> rs = (cos_i - n * ct) / (cos_i + n * ct);
  const std::complex<double> rp = (n * cos_i - ct) / (n * cos_i + ct);
  return 0.5 * (std::norm(rs) + std::norm(rp));
}
double fresnel_real(double cos_i, double n) {
  const double s2t = (1 - cos_i * cos_i) / (n * n);
  if (s2t >= 1) return 1.0;
  return fresnel_complex(cos_i, std::complex<double>(n, 0.0));
}

// ---- Helpers ----------------------------------------------------------------

SurfaceInteraction seen_at(double theta_deg) { return surface_seen_from(direction_at(theta_deg * kDeg)); }

// The same surface turned so that its normal is +y: the harness bins and
// integrates in world cos(theta) and phi, whose quadrature resolves
// features near the poles +-z poorly (a bin's midpoints lie >= 5 deg from
// the pole). Lobes around the normal or along it (straight-through
// transmission) then lie on the equator, where the bins are well resolved,
// and the horizon (where the pdf of a reflection lobe jumps to 0) is the
// plane y = 0, the bin boundaries phi = 0 and phi = pi.
SurfaceInteraction tilted_seen_at(double theta_deg) {
  SurfaceInteraction si;
  si.ng = Vec3::UnitY();
  si.sh = Frame(si.ng);
  si.wi = si.sh.to_world(direction_at(theta_deg * kDeg)).normalized();
  return si;
}

void check_sampling(const std::string& name, const std::string& xml, const std::vector<double>& thetas_deg,
                    long n = 250000) {
  const auto bsdf = make_bsdf(xml);
  for (double theta : thetas_deg) {
    const Chi2Result r = chi2_sampling(*bsdf, tilted_seen_at(theta), n, 101 + static_cast<std::uint64_t>(theta));
    std::printf("[chi2 %s] theta %.0f deg: chi2 %.1f over %d dof, p %.3g; pdf mass %.4f vs binned %.4f; "
                "weight error %.2g, pdf error %.2g\n",
                name.c_str(), theta, r.statistic, r.dof, r.p_value, r.pdf_mass, r.binned_fraction(),
                r.max_weight_error, r.max_pdf_error);
    EXPECT_GT(r.p_value, 0.01 / thetas_deg.size()) << name << " at " << theta << " deg; worst " << r.worst_bin;
    EXPECT_NEAR(r.pdf_mass, r.binned_fraction(), 0.01) << name << " at " << theta << " deg";
    EXPECT_LT(r.max_weight_error, 1e-6) << name << " at " << theta << " deg";
    EXPECT_LT(r.max_pdf_error, 1e-6) << name << " at " << theta << " deg";
    EXPECT_GT(r.binned_fraction(), 0.3) << name << ": most samples failed at " << theta << " deg";
  }
}

// Albedo by sampling and by quadrature; returns the sampled one.
Color check_albedo(const std::string& name, const std::string& xml, double theta, double eta = 1.0,
                   double tol = 0.01, long n = 200000) {
  const auto bsdf = make_bsdf(xml);
  const Albedo a = albedo(*bsdf, tilted_seen_at(theta), n, 7, eta);
  std::printf("[albedo %s] theta %.0f deg: sampled (%.4f %.4f %.4f), quadrature (%.4f %.4f %.4f); loss %.4f\n",
              name.c_str(), theta, a.sampled[0], a.sampled[1], a.sampled[2], a.quadrature[0], a.quadrature[1],
              a.quadrature[2], 1 - a.sampled.mean());
  for (int ch = 0; ch < 3; ++ch) {
    EXPECT_NEAR(a.sampled[ch], a.quadrature[ch], tol) << name << " at " << theta << " deg";
    EXPECT_LE(a.sampled[ch], 1 + tol) << name << " reflects more than it receives at " << theta << " deg";
  }
  return a.sampled;
}

// Mean sample weight, optionally split into reflected and transmitted parts
// (energy: the harness's radiance scaling undone with eta).
struct Split {
  Color reflected = Color::Zero(), transmitted = Color::Zero();
};
Split sampled_split(const Bsdf& bsdf, const SurfaceInteraction& si, long n, double eta, std::uint64_t seed) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  Split s;
  const bool outside = si.wi.dot(si.ng) > 0;
  for (long i = 0; i < n; ++i) {
    const double u1 = u(rng);
    const Vec2 u2(u(rng), u(rng));
    const auto b = bsdf.sample(si, u1, u2);
    if (!b) continue;
    if (b->transmission) s.transmitted += b->weight * (outside ? eta * eta : 1 / (eta * eta));
    else s.reflected += b->weight;
  }
  s.reflected /= double(n);
  s.transmitted /= double(n);
  return s;
}

// The distribution alone as a "BSDF" whose sampled direction is the
// microfacet normal: chi-square of Microfacet::sample against Microfacet::pdf.
class NormalsAsBsdf final : public Bsdf {
 public:
  explicit NormalsAsBsdf(const Microfacet& mf) : mf_(mf) {}
  std::optional<BsdfSample> sample(const SurfaceInteraction& si, double, const Vec2& u2) const override {
    BsdfSample s;
    s.wo = si.sh.to_world(mf_.sample(si.sh.to_local(si.wi), u2));
    s.pdf = pdf(si, s.wo);
    s.weight = Color::Ones();
    if (!(s.pdf > 0)) return std::nullopt;
    return s;
  }
  Color eval(const SurfaceInteraction& si, const Vec3& m) const override { return Color::Constant(pdf(si, m)); }
  double pdf(const SurfaceInteraction& si, const Vec3& m) const override {
    return mf_.pdf(si.sh.to_local(si.wi), si.sh.to_local(m));
  }
  bool is_delta() const override { return false; }
  Color albedo_estimate() const override { return Color::Ones(); }

 private:
  Microfacet mf_;
};

// Quadrature over the upper hemisphere in (theta, phi), theta refined where
// narrow lobes live (nt x np midpoints).
template <typename F>
double hemisphere_integral(F f, int nt = 3000, int np = 256) {
  double sum = 0;
  const double dt = 0.5 * M_PI / nt, dp = 2 * M_PI / np;
  for (int i = 0; i < nt; ++i) {
    const double t = (i + 0.5) * dt, st = std::sin(t), ct = std::cos(t);
    for (int j = 0; j < np; ++j) {
      const double p = (j + 0.5) * dp;
      sum += f(Vec3(st * std::cos(p), st * std::sin(p), ct)) * st * dt * dp;
    }
  }
  return sum;
}

const std::vector<Microfacet> kDistributions = {
    {Microfacet::Type::GGX, 0.05, 0.05},   {Microfacet::Type::GGX, 0.3, 0.3},
    {Microfacet::Type::GGX, 1.0, 1.0},     {Microfacet::Type::GGX, 0.1, 0.5},
    {Microfacet::Type::Beckmann, 0.05, 0.05}, {Microfacet::Type::Beckmann, 0.3, 0.3},
    {Microfacet::Type::Beckmann, 1.0, 1.0}, {Microfacet::Type::Beckmann, 0.5, 0.1},
};

// ---- Distributions ------------------------------------------------------------

TEST(MicrofacetDistribution, ProjectedMicrofacetAreaIsOne) {
  for (const Microfacet& mf : kDistributions) {
    const double area = hemisphere_integral([&](const Vec3& m) { return mf.D(m) * m.z(); });
    std::printf("[microfacet %s] integral of D(m) cos(theta_m) = %.6f\n", mf.describe().c_str(), area);
    // GGX's tail is heavy: at alpha 1 the last theta cell holds the most error.
    EXPECT_NEAR(area, 1.0, 2e-3) << mf.describe();
  }
}

TEST(MicrofacetDistribution, VisibleNormalsIntegrateToCosThetaI) {
  // ∫ G1(wi, m) max(0, wi·m) D(m) dm = cos(theta_i) holds only with the
  // Lambda that belongs to D (Heitz 2014, eq. 16): a check of Lambda.
  for (const Microfacet& mf : kDistributions)
    for (double theta : {0.0, 40.0, 70.0, 85.0, 89.0}) {
      const Vec3 wi = direction_at(theta * kDeg, 0.7);
      const double v = hemisphere_integral([&](const Vec3& m) { return mf.G1(wi, m) * std::max(0.0, wi.dot(m)) * mf.D(m); });
      const double rel = v / wi.z();
      if (theta == 85.0 || theta == 0.0)
        std::printf("[microfacet %s] theta %.0f: visible-normal integral / cos = %.6f\n", mf.describe().c_str(), theta, rel);
      EXPECT_NEAR(rel, 1.0, 3e-3) << mf.describe() << " at " << theta << " deg";
    }
}

TEST(MicrofacetDistribution, MaskingIsOneAtNormalIncidenceAndFallsAtGrazing) {
  // Lambda's closed forms at known points: 0 along the normal; for GGX at
  // alpha tan(theta) = 1, (sqrt(2) - 1) / 2; for Beckmann at a = 1,
  // (exp(-1) / sqrt(pi) - erfc(1)) / 2.
  const Microfacet ggx(Microfacet::Type::GGX, 0.5, 0.5), beck(Microfacet::Type::Beckmann, 0.5, 0.5);
  const Vec3 up = Vec3::UnitZ();
  EXPECT_DOUBLE_EQ(ggx.Lambda(up), 0.0);
  EXPECT_DOUBLE_EQ(beck.Lambda(up), 0.0);
  const double theta = std::atan(2.0);  // alpha tan(theta) = 1
  const Vec3 w = direction_at(theta, 1.1);
  EXPECT_NEAR(ggx.Lambda(w), (std::sqrt(2.0) - 1) / 2, 1e-12);
  EXPECT_NEAR(beck.Lambda(w), (std::exp(-1.0) / std::sqrt(M_PI) - std::erfc(1.0)) / 2, 1e-12);
  EXPECT_EQ(ggx.G1(Vec3::UnitX(), up), 0.0);                 // exactly grazing: fully masked
  EXPECT_EQ(beck.G1(Vec3::UnitY(), up), 0.0);
  EXPECT_EQ(ggx.G1(w, -w), 0.0);                             // the back of a facet
}

TEST(MicrofacetDistribution, SamplingMatchesPdf) {
  struct C {
    Microfacet mf;
    std::vector<double> thetas;
  };
  const std::vector<C> cases = {
      {{Microfacet::Type::GGX, 0.3, 0.3}, {0, 45, 85}},
      {{Microfacet::Type::GGX, 0.15, 0.45}, {30, 80}},
      {{Microfacet::Type::Beckmann, 0.3, 0.3}, {0, 45, 85}},
      {{Microfacet::Type::Beckmann, 0.45, 0.15}, {30, 80}},
      {{Microfacet::Type::Beckmann, 1.0, 1.0}, {60, 89}},
      {{Microfacet::Type::GGX, 0.3, 0.3, false}, {0, 60}},
      {{Microfacet::Type::Beckmann, 0.2, 0.4, false}, {0, 60}},
  };
  for (const C& c : cases) {
    const NormalsAsBsdf normals(c.mf);
    for (double theta : c.thetas) {
      const Chi2Result r = chi2_sampling(normals, tilted_seen_at(theta), 200000, 11 + static_cast<std::uint64_t>(theta));
      std::printf("[chi2 normals %s%s] theta %.0f: chi2 %.1f over %d dof, p %.3g, pdf mass %.4f\n",
                  c.mf.describe().c_str(), c.mf.sample_visible ? "" : ", D cos", theta, r.statistic, r.dof,
                  r.p_value, r.pdf_mass);
      EXPECT_GT(r.p_value, 0.01 / c.thetas.size()) << c.mf.describe() << " at " << theta << "; " << r.worst_bin;
      EXPECT_NEAR(r.pdf_mass, 1.0, 0.01) << c.mf.describe() << " at " << theta;
      EXPECT_EQ(r.failed, 0) << c.mf.describe() << " at " << theta;
    }
  }
}

TEST(MicrofacetDistribution, NoNanAtDegenerateInputs) {
  // Roughness 0 is clamped, grazing and below-surface wi, and the corners of
  // the sample square all give finite normals and densities.
  const std::vector<Vec3> wis = {Vec3::UnitZ(), direction_at(1e-9), direction_at(M_PI / 2 - 1e-9),
                                 direction_at(M_PI / 2), Vec3::UnitX(), direction_at(M_PI / 2 + 1e-9), -Vec3::UnitZ()};
  const std::vector<Vec2> us = {Vec2(0, 0), Vec2(1 - 1e-16, 1 - 1e-16), Vec2(0.5, 0.5), Vec2(1e-300, 0.999999)};
  for (auto type : {Microfacet::Type::GGX, Microfacet::Type::Beckmann})
    for (double alpha : {0.0, 1e-6, 0.3, 2.0})
      for (bool visible : {true, false}) {
        const Microfacet mf(type, alpha, alpha, visible);
        EXPECT_GE(mf.ax, Microfacet::kMinAlpha);
        for (const Vec3& wi : wis)
          for (const Vec2& u : us) {
            const Vec3 m = mf.sample(wi, u);
            ASSERT_TRUE(m.allFinite()) << mf.describe() << " wi " << wi.transpose() << " u " << u.transpose();
            EXPECT_GE(m.z(), 0.0);
            EXPECT_TRUE(std::isfinite(mf.pdf(wi, m)));
            EXPECT_TRUE(std::isfinite(mf.D(m)));
            EXPECT_TRUE(std::isfinite(mf.G(wi, m, m)));
          }
      }
}

// ---- roughconductor ---------------------------------------------------------------

std::string rough_conductor(const std::string& dist, const std::string& alpha, const std::string& extra = "") {
  return "<bsdf type=\"roughconductor\"><string name=\"distribution\" value=\"" + dist + "\"/>" + alpha + extra +
         "</bsdf>";
}
std::string alpha(double a) { return "<float name=\"alpha\" value=\"" + std::to_string(a) + "\"/>"; }
std::string alpha_uv(double u, double v) {
  return "<float name=\"alpha_u\" value=\"" + std::to_string(u) + "\"/><float name=\"alpha_v\" value=\"" +
         std::to_string(v) + "\"/>";
}

TEST(RoughConductorSampling, GgxAndBeckmannIncludingGrazing) {
  check_sampling("roughconductor ggx 0.3", rough_conductor("ggx", alpha(0.3)), {0, 30, 60, 80, 85});
  check_sampling("roughconductor beckmann 0.3 Au", rough_conductor("beckmann", alpha(0.3), "<string name=\"material\" value=\"Au\"/>"),
                 {0, 30, 60, 80, 85});
}

TEST(RoughConductorSampling, AnisotropicAndWithoutVisibleNormals) {
  check_sampling("roughconductor ggx 0.15/0.5", rough_conductor("ggx", alpha_uv(0.15, 0.5)), {20, 70, 85});
  check_sampling("roughconductor beckmann 0.5/0.2", rough_conductor("beckmann", alpha_uv(0.5, 0.2)), {20, 70});
  check_sampling("roughconductor ggx 0.4 D cos",
                 rough_conductor("ggx", alpha(0.4), "<boolean name=\"sample_visible\" value=\"false\"/>"), {0, 60, 82});
}

TEST(RoughConductorFurnace, PerfectConductorAtLowRoughnessKeepsNearlyEverything) {
  for (const char* dist : {"ggx", "beckmann"}) {
    const auto bsdf = make_bsdf(rough_conductor(dist, alpha(0.05)));
    for (double theta : {0.0, 30.0, 60.0, 70.0, 80.0}) {
      const Albedo a = albedo(*bsdf, seen_at(theta), 100000, 3);
      std::printf("[furnace roughconductor %s 0.05] theta %.0f: albedo %.5f\n", dist, theta, a.sampled[0]);
      // GGX's long tail sends some light to grazing angles, where shadowing
      // removes it: 1.4 % at 70 deg, more beyond.
      EXPECT_GE(a.sampled[0], theta <= 60 ? 0.99 : theta <= 70 ? 0.98 : 0.95) << dist << " at " << theta;
      EXPECT_LE(a.sampled[0], 1.0 + 1e-9) << dist << " at " << theta;  // weight = G1(wo) <= 1 per sample
    }
  }
}

TEST(RoughConductorFurnace, SingleScatteringLosesEnergyAtHighRoughness) {
  // Single-scattering microfacet models drop the light that hits a second
  // facet (Heitz et al. 2016): the albedo stays <= 1 and falls with alpha.
  for (const char* dist : {"ggx", "beckmann"})
    for (double a : {0.5, 1.0}) {
      for (double theta : {0.0, 60.0, 80.0}) {
        const Color al = check_albedo(std::string("roughconductor ") + dist + " " + std::to_string(a).substr(0, 3),
                                      rough_conductor(dist, alpha(a)), theta);
        if (a == 1.0 && theta == 60.0) {
          EXPECT_LT(al[0], 0.97) << dist << ": a surface this rough must lose energy";
        }
      }
    }
}

TEST(RoughConductorFurnace, NamedMaterialAgreesWithQuadrature) {
  check_albedo("roughconductor ggx 0.3 Cu", rough_conductor("ggx", alpha(0.3), "<string name=\"material\" value=\"Cu\"/>"), 45);
  check_albedo("roughconductor beckmann 0.2/0.6 Al",
               rough_conductor("beckmann", alpha_uv(0.2, 0.6), "<string name=\"material\" value=\"Al\"/>"), 75);
}

TEST(RoughConductorLimit, SmallRoughnessApproachesFresnelOfTheSmoothConductor) {
  // Gold-like eta / k given explicitly (not the table), alpha 0.01: the
  // albedo is the Fresnel reflectance at theta_i, to within the spread of
  // the facet angles; the smooth conductor's delta weight must agree too.
  const std::string ior = "<rgb name=\"eta\" value=\"0.143, 0.375, 1.442\"/><rgb name=\"k\" value=\"3.983, 2.386, 1.603\"/>";
  const double eta[3] = {0.143, 0.375, 1.442}, k[3] = {3.983, 2.386, 1.603};
  const auto smooth = make_bsdf("<bsdf type=\"conductor\">" + ior + "</bsdf>");
  for (const char* dist : {"ggx", "beckmann"}) {
    const auto rough = make_bsdf(rough_conductor(dist, alpha(0.01), ior));
    for (double theta : {0.0, 45.0, 75.0}) {
      const SurfaceInteraction si = seen_at(theta);
      const Albedo a = albedo(*rough, si, 50000, 9);
      const auto s = smooth->sample(si, 0.5, Vec2(0.5, 0.5));
      ASSERT_TRUE(s);
      for (int ch = 0; ch < 3; ++ch) {
        const double f = fresnel_complex(std::cos(theta * kDeg), std::complex<double>(eta[ch], k[ch]));
        if (ch == 0)
          std::printf("[limit roughconductor %s 0.01] theta %.0f: albedo %.5f, Fresnel %.5f, smooth conductor %.5f\n",
                      dist, theta, a.sampled[ch], f, s->weight[ch]);
        EXPECT_NEAR(a.sampled[ch], f, 0.01) << dist << " channel " << ch << " at " << theta;
        EXPECT_NEAR(s->weight[ch], f, 1e-9) << "smooth conductor, channel " << ch << " at " << theta;
      }
    }
  }
}

TEST(RoughConductorMaterials, NamedMaterialEqualsItsIor) {
  // material="Cu" must behave as the table's eta / k given by hand; and the
  // smooth conductor now knows the same names.
  Color eta, k;
  ASSERT_TRUE(conductor_material("Cu", &eta, &k));
  EXPECT_FALSE(conductor_material("Unobtainium", &eta, &k));
  char ior[200];
  std::snprintf(ior, sizeof ior, "<rgb name=\"eta\" value=\"%.17g, %.17g, %.17g\"/><rgb name=\"k\" value=\"%.17g, %.17g, %.17g\"/>",
                eta[0], eta[1], eta[2], k[0], k[1], k[2]);
  const auto named = make_bsdf(rough_conductor("ggx", alpha(0.2), "<string name=\"material\" value=\"Cu\"/>"));
  const auto given = make_bsdf(rough_conductor("ggx", alpha(0.2), ior));
  const auto smooth = make_bsdf("<bsdf type=\"conductor\"><string name=\"material\" value=\"Cu\"/></bsdf>");
  const SurfaceInteraction si = seen_at(50);
  const Vec3 wo = direction_at(40 * kDeg, 0.3 + M_PI);
  EXPECT_TRUE((named->eval(si, wo) - given->eval(si, wo)).abs().maxCoeff() < 1e-12);
  const auto s = smooth->sample(si, 0.5, Vec2(0.5, 0.5));
  ASSERT_TRUE(s);
  for (int ch = 0; ch < 3; ++ch)
    EXPECT_NEAR(s->weight[ch], fresnel_complex(std::cos(50 * kDeg), std::complex<double>(eta[ch], k[ch])), 1e-9);
  // Copper reflects red most (the reason it looks copper).
  EXPECT_GT(s->weight[0], s->weight[1]);
  EXPECT_GT(s->weight[1], s->weight[2] - 0.05);
}

TEST(RoughConductorSides, BlackFromBelowAndNoNan) {
  const auto bsdf = make_bsdf(rough_conductor("ggx", alpha(0.0)));  // clamped to 1e-4
  const SurfaceInteraction below = seen_at(120);
  EXPECT_FALSE(bsdf->sample(below, 0.5, Vec2(0.3, 0.3)));
  EXPECT_TRUE(is_black(bsdf->eval(below, direction_at(30 * kDeg))));
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (double theta : {0.0, 89.99, 90.0}) {
    const SurfaceInteraction si = seen_at(theta);
    for (int i = 0; i < 2000; ++i) {
      const auto s = bsdf->sample(si, u(rng), Vec2(u(rng), u(rng)));
      if (s) {
        EXPECT_TRUE(s->weight.allFinite()) << theta;
        EXPECT_TRUE(std::isfinite(s->pdf)) << theta;
      }
      const Vec3 wo = square_to_uniform_sphere(Vec2(u(rng), u(rng)));
      EXPECT_TRUE(bsdf->eval(si, wo).allFinite());
      EXPECT_TRUE(std::isfinite(bsdf->pdf(si, wo)));
    }
  }
}

// ---- roughdielectric ------------------------------------------------------------

std::string rough_dielectric(const std::string& dist, const std::string& alpha_xml) {
  return "<bsdf type=\"roughdielectric\"><string name=\"distribution\" value=\"" + dist + "\"/>" + alpha_xml +
         "<float name=\"int_ior\" value=\"1.5\"/><float name=\"ext_ior\" value=\"1\"/></bsdf>";
}

TEST(RoughDielectricSampling, BothSidesIncludingGrazing) {
  // theta > 90: seen from inside (120 and 150 lie beyond the critical angle
  // 41.8 deg from the inner normal, where most light is reflected).
  // GGX from outside stops at 75 deg here: see the next test for 85.
  check_sampling("roughdielectric ggx 0.3", rough_dielectric("ggx", alpha(0.3)), {0, 30, 60, 75, 100, 120, 150, 180});
  check_sampling("roughdielectric beckmann 0.3", rough_dielectric("beckmann", alpha(0.3)), {0, 45, 85, 135, 170});
}

TEST(RoughDielectricSampling, GgxGrazingTransmissionEdge) {
  // GGX keeps D > 0 for facets at 90 deg, so seen from 85 deg its
  // transmission pdf jumps from 0 to ~1.2 along the curve of directions
  // refracted by horizontal facets, just below the horizon. The harness's
  // 12 x 12 midpoints per bin misjudge the bin that curve crosses by 6 %
  // (at 3M samples chi2_sampling fails there on that bin alone), so that
  // bin is tested here on its own against a 192 x 192 quadrature of pdf().
  const auto bsdf = make_bsdf(rough_dielectric("ggx", alpha(0.3)));
  const SurfaceInteraction si = tilted_seen_at(85);
  const double z0 = 0.2, z1 = 0.3, p0 = M_PI, p1 = M_PI + 2 * M_PI / 40;  // world z and phi
  auto inside = [&](const Vec3& w) {
    double phi = std::atan2(w.y(), w.x());
    if (phi < 0) phi += 2 * M_PI;
    return w.z() >= z0 && w.z() < z1 && phi >= p0 && phi < p1;
  };
  constexpr int k = 192;
  double mass = 0;
  for (int a = 0; a < k; ++a)
    for (int c = 0; c < k; ++c) {
      const double z = z0 + (a + 0.5) / k * (z1 - z0), phi = p0 + (c + 0.5) / k * (p1 - p0), r = std::sqrt(1 - z * z);
      mass += bsdf->pdf(si, Vec3(r * std::cos(phi), r * std::sin(phi), z)) * ((z1 - z0) / k) * ((p1 - p0) / k);
    }
  const long n = 1000000;  // a 6 % error in the expected count is then 6 sigma
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  long hits = 0;
  for (long i = 0; i < n; ++i) {
    const double u1 = u(rng);
    const Vec2 u2(u(rng), u(rng));
    const auto s = bsdf->sample(si, u1, u2);
    if (s && inside(s->wo)) ++hits;
  }
  const double expected = mass * n, sigma = std::sqrt(expected);
  std::printf("[edge bin roughdielectric ggx 0.3, 85 deg] observed %ld, expected %.1f (sigma %.1f)\n", hits, expected, sigma);
  ASSERT_GT(expected, 1000);  // the bin does hold the edge's mass
  EXPECT_NEAR(double(hits), expected, 4 * sigma);
}

TEST(RoughDielectricSampling, AnisotropicAndWithoutVisibleNormals) {
  check_sampling("roughdielectric ggx 0.15/0.45", rough_dielectric("ggx", alpha_uv(0.15, 0.45)), {30, 80, 160});
  check_sampling("roughdielectric beckmann 0.4 D cos",
                 "<bsdf type=\"roughdielectric\"><float name=\"alpha\" value=\"0.4\"/>"
                 "<boolean name=\"sample_visible\" value=\"false\"/></bsdf>",
                 {0, 50, 130});
}

TEST(RoughDielectricFurnace, EnergyAtMostOneAndNearOneWhenSmooth) {
  for (const char* dist : {"ggx", "beckmann"}) {
    for (double theta : {0.0, 45.0, 80.0, 120.0, 170.0})
      check_albedo(std::string("roughdielectric ") + dist + " 0.3", rough_dielectric(dist, alpha(0.3)), theta, 1.5);
    const auto smooth_ish = make_bsdf(rough_dielectric(dist, alpha(0.05)));
    for (double theta : {0.0, 45.0, 70.0, 135.0, 170.0}) {
      const Albedo a = albedo(*smooth_ish, seen_at(theta), 100000, 13, 1.5);
      std::printf("[furnace roughdielectric %s 0.05] theta %.0f: energy %.5f\n", dist, theta, a.sampled[0]);
      EXPECT_GE(a.sampled[0], 0.98) << dist << " at " << theta;
      EXPECT_LE(a.sampled[0], 1.0 + 1e-9) << dist << " at " << theta;  // weights: (1 - F or F) G1(wo) <= 1
    }
  }
}

TEST(RoughDielectricLimit, SmallRoughnessSplitsAsTheSmoothFresnel) {
  // At alpha 0.01 the reflected share of the energy is the Fresnel
  // reflectance of the smooth interface, from outside (eta 1.5) and from
  // inside (1 / 1.5, total internal reflection beyond 41.8 deg).
  for (const char* dist : {"ggx", "beckmann"}) {
    const auto bsdf = make_bsdf(rough_dielectric(dist, alpha(0.01)));
    for (double theta : {0.0, 50.0, 75.0, 150.0, 170.0}) {
      const double ci = std::cos(theta * kDeg);
      const double f = ci > 0 ? fresnel_real(ci, 1.5) : fresnel_real(-ci, 1 / 1.5);
      const Split s = sampled_split(*bsdf, seen_at(theta), 100000, 1.5, 21);
      std::printf("[limit roughdielectric %s 0.01] theta %.0f: reflected %.5f (Fresnel %.5f), transmitted %.5f (%.5f)\n",
                  dist, theta, s.reflected[0], f, s.transmitted[0], 1 - f);
      EXPECT_NEAR(s.reflected[0], f, 0.01) << dist << " at " << theta;
      EXPECT_NEAR(s.transmitted[0], 1 - f, 0.01) << dist << " at " << theta;
    }
  }
}

TEST(RoughDielectricSides, ReflectionAndTransmissionScales) {
  // specular_reflectance scales only reflected, specular_transmission only
  // transmitted light, on both sides; transmitted radiance carries 1/eta^2
  // entering (checked against the smooth dielectric's own scaling).
  const auto plain = make_bsdf(rough_dielectric("ggx", alpha(0.2)));
  const auto scaled = make_bsdf(
      "<bsdf type=\"roughdielectric\"><string name=\"distribution\" value=\"ggx\"/>" + alpha(0.2) +
      "<float name=\"int_ior\" value=\"1.5\"/><float name=\"ext_ior\" value=\"1\"/>"
      "<rgb name=\"specular_reflectance\" value=\"0.5\"/><rgb name=\"specular_transmission\" value=\"0.25\"/></bsdf>");
  for (double theta : {30.0, 150.0}) {
    const SurfaceInteraction si = seen_at(theta);
    const Vec3 refl = direction_at((theta < 90 ? 35 : 145) * kDeg, 0.3 + M_PI);
    const Vec3 trans = direction_at((theta < 90 ? 160 : 15) * kDeg, 0.3 + M_PI);
    EXPECT_NEAR(scaled->eval(si, refl)[0], 0.5 * plain->eval(si, refl)[0], 1e-12);
    EXPECT_NEAR(scaled->eval(si, trans)[0], 0.25 * plain->eval(si, trans)[0], 1e-12);
    EXPECT_GT(plain->eval(si, trans)[0], 0.0) << theta;
    EXPECT_DOUBLE_EQ(scaled->pdf(si, trans), plain->pdf(si, trans));
  }
  // Low roughness at normal incidence: transmitted weight ~ (1 - F) / eta^2.
  const auto smooth_ish = make_bsdf(rough_dielectric("ggx", alpha(0.001)));
  const Split s = sampled_split(*smooth_ish, seen_at(0), 20000, 1.0, 5);  // eta 1: radiance weights
  EXPECT_NEAR(s.transmitted[0], (1 - fresnel_real(1, 1.5)) / (1.5 * 1.5), 2e-3);
}

}  // namespace
}  // namespace lfsim::render::test
