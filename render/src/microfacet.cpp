// Microfacet distributions (lfsim/render/internal/microfacet.h) and the
// conductor IOR table.
#include "lfsim/render/internal/microfacet.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

namespace lfsim::render {
namespace {

constexpr double kSqrtPi = 1.7724538509055160273;

// Inverse error function: Giles' single-precision polynomial ("Approximating
// the erfinv function", GPU Computing Gems, 2011) as the start, then Newton
// steps on erf(x) = y to double precision. |y| is clamped just below 1.
double erfinv(double y) {
  y = std::clamp(y, -1.0 + 1e-16, 1.0 - 1e-16);
  double w = -std::log((1.0 - y) * (1.0 + y)), p;
  if (w < 5.0) {
    w -= 2.5;
    p = 2.81022636e-08;
    p = 3.43273939e-07 + p * w;
    p = -3.5233877e-06 + p * w;
    p = -4.39150654e-06 + p * w;
    p = 0.00021858087 + p * w;
    p = -0.00125372503 + p * w;
    p = -0.00417768164 + p * w;
    p = 0.246640727 + p * w;
    p = 1.50140941 + p * w;
  } else {
    w = std::sqrt(w) - 3.0;
    p = -0.000200214257;
    p = 0.000100950558 + p * w;
    p = 0.00134934322 + p * w;
    p = -0.00367342844 + p * w;
    p = 0.00573950773 + p * w;
    p = -0.0076224613 + p * w;
    p = 0.00943887047 + p * w;
    p = 1.00167406 + p * w;
    p = 2.83297682 + p * w;
  }
  double x = p * y;
  for (int i = 0; i < 2; ++i) {
    const double d = 2.0 / kSqrtPi * std::exp(-x * x);
    if (!(d > 0)) break;
    x -= (std::erf(x) - y) / d;
  }
  return x;
}

// Visible slopes of the unit-roughness Beckmann distribution seen from polar
// angle theta (azimuth 0). The visible slope density is
//   p(x, y) ∝ P22(x, y) (1 - x tan(theta)) on x < cot(theta),
// P22 = exp(-x^2 - y^2) / pi (Heitz & d'Eon 2014). It separates: y is normal
// with variance 1/2, y = erfinv(2 u - 1); x has the CDF, in b = erf(x),
//   F(b) = N [(1 + b) + tan(theta) / sqrt(pi) exp(-erfinv(b)^2)],
//   dF/db = N (1 - x tan(theta)),  1/N = F-bracket at b = erf(cot(theta)),
// which is inverted by Newton's method kept inside a bisection bracket.
Vec2 beckmann_visible_slopes(double cos_theta, const Vec2& u) {
  cos_theta = std::max(cos_theta, 1e-9);  // exactly grazing: tan(theta) finite (pdf() is 0 there anyway)
  const double ux = std::clamp(u.x(), 1e-12, 1 - 1e-12), uy = std::clamp(u.y(), 1e-12, 1 - 1e-12);
  const double y = erfinv(2 * uy - 1);
  if (cos_theta > 1 - 1e-10) {  // normal incidence: the slopes of D itself
    const double r = std::sqrt(-std::log(1 - ux)), phi = 2 * kPi * uy;
    return Vec2(r * std::cos(phi), r * std::sin(phi));
  }
  const double sin_theta = std::sqrt(std::max(0.0, 1 - cos_theta * cos_theta));
  const double tan_theta = sin_theta / cos_theta, cot_theta = cos_theta / sin_theta;
  const double c_tan = tan_theta / kSqrtPi;
  double lo = -1, hi = std::erf(cot_theta);
  const double norm = 1 / (1 + hi + c_tan * std::exp(-cot_theta * cot_theta));
  double b = lo + ux * (hi - lo);
  for (int it = 0; it < 80; ++it) {
    if (!(b > lo && b < hi)) b = 0.5 * (lo + hi);
    const double x = erfinv(b);
    const double g = norm * (1 + b + c_tan * std::exp(-x * x)) - ux;
    if (std::abs(g) < 1e-13) break;
    if (g > 0) hi = b; else lo = b;
    const double dg = norm * (1 - x * tan_theta);
    b = dg > 0 ? b - g / dg : 0.5 * (lo + hi);
    if (hi - lo < 1e-15) break;
  }
  return Vec2(erfinv(b), y);
}

}  // namespace

Microfacet::Microfacet(Type t, double alpha_u, double alpha_v, bool visible)
    : type(t), ax(std::max(alpha_u, kMinAlpha)), ay(std::max(alpha_v, kMinAlpha)), sample_visible(visible) {}

double Microfacet::D(const Vec3& m) const {
  if (!(m.z() > 0)) return 0.0;
  const double z2 = m.z() * m.z();
  const double e = (m.x() * m.x()) / (ax * ax) + (m.y() * m.y()) / (ay * ay);
  if (type == Type::Beckmann) return std::exp(-e / z2) / (kPi * ax * ay * z2 * z2);
  const double t = e + z2;
  return 1.0 / (kPi * ax * ay * t * t);
}

double Microfacet::Lambda(const Vec3& w) const {
  // alpha^2 tan^2(theta) along w's azimuth.
  const double z2 = w.z() * w.z();
  const double a2t2 = (ax * ax * w.x() * w.x() + ay * ay * w.y() * w.y());
  if (a2t2 <= 0) return 0.0;
  if (z2 <= 0) return kInf;
  if (type == Type::GGX) return 0.5 * (std::sqrt(1 + a2t2 / z2) - 1);
  // Beckmann, exact: a = 1 / (alpha tan theta),
  // Lambda = (exp(-a^2) / (a sqrt(pi)) - erfc(a)) / 2.
  const double a = std::sqrt(z2 / a2t2);
  return std::max(0.0, 0.5 * (std::exp(-a * a) / (a * kSqrtPi) - std::erfc(a)));
}

double Microfacet::G1(const Vec3& w, const Vec3& m) const {
  if (!(w.dot(m) * w.z() > 0)) return 0.0;
  return 1.0 / (1.0 + Lambda(w));
}

Vec3 Microfacet::sample(const Vec3& wi_in, const Vec2& u) const {
  const Vec3 wi = wi_in.z() < 0 ? Vec3(-wi_in) : wi_in;
  if (!sample_visible) {
    // D(m) m.z is the slope density P22: radial CDF 1 - exp(-r^2) (Beckmann)
    // or r^2 / (1 + r^2) (GGX) at unit roughness, then scaled by ax, ay.
    const double ux = std::min(u.x(), 1 - 1e-16);
    const double r = type == Type::Beckmann ? std::sqrt(-std::log(1 - ux)) : std::sqrt(ux / (1 - ux));
    const double phi = 2 * kPi * u.y();
    return Vec3(-ax * r * std::cos(phi), -ay * r * std::sin(phi), 1.0).normalized();
  }
  // Stretch to unit roughness, where the visible normals are known.
  const Vec3 ws = Vec3(ax * wi.x(), ay * wi.y(), wi.z()).normalized();
  if (type == Type::GGX) {
    // Heitz 2018, "Sampling the GGX distribution of visible normals": a
    // uniform point on the projected hemisphere, warped by the half-disk
    // foreshortening, lifted to the hemisphere around ws.
    const double len2 = ws.x() * ws.x() + ws.y() * ws.y();
    const Vec3 t1 = len2 > 0 ? Vec3(Vec3(-ws.y(), ws.x(), 0) / std::sqrt(len2)) : Vec3(Vec3::UnitX());
    const Vec3 t2 = ws.cross(t1);
    const double r = std::sqrt(u.x()), phi = 2 * kPi * u.y();
    const double p1 = r * std::cos(phi);
    const double s = 0.5 * (1 + ws.z());
    const double p2 = (1 - s) * std::sqrt(std::max(0.0, 1 - p1 * p1)) + s * r * std::sin(phi);
    const Vec3 nh = p1 * t1 + p2 * t2 + std::sqrt(std::max(0.0, 1 - p1 * p1 - p2 * p2)) * ws;
    return Vec3(ax * nh.x(), ay * nh.y(), std::max(0.0, nh.z())).normalized();
  }
  // Beckmann (Heitz & d'Eon 2014): slopes in ws's azimuthal frame, rotated
  // back and unstretched; the normal of slope (x, y) is (-x, -y, 1).
  const Vec2 s = beckmann_visible_slopes(ws.z(), u);
  const double rxy = std::sqrt(ws.x() * ws.x() + ws.y() * ws.y());
  const double c = rxy > 0 ? ws.x() / rxy : 1.0, sn = rxy > 0 ? ws.y() / rxy : 0.0;
  const double x = (c * s.x() - sn * s.y()) * ax, y = (sn * s.x() + c * s.y()) * ay;
  const Vec3 m = Vec3(-x, -y, 1.0).normalized();
  return m.allFinite() ? m : Vec3(Vec3::UnitZ());
}

double Microfacet::pdf(const Vec3& wi_in, const Vec3& m) const {
  if (!(m.z() > 0)) return 0.0;
  if (!sample_visible) return D(m) * m.z();
  const Vec3 wi = wi_in.z() < 0 ? Vec3(-wi_in) : wi_in;
  if (!(wi.z() > 0)) return 0.0;
  return D(m) * G1(wi, m) * std::max(0.0, wi.dot(m)) / wi.z();
}

std::string Microfacet::describe() const {
  char buf[96];
  const char* name = type == Type::GGX ? "ggx" : "beckmann";
  if (isotropic()) std::snprintf(buf, sizeof buf, "%s, alpha %g", name, ax);
  else std::snprintf(buf, sizeof buf, "%s, alpha_u %g, alpha_v %g", name, ax, ay);
  return buf;
}

Microfacet parse_microfacet(const scenes::SceneNode& n) {
  Microfacet::Type type = Microfacet::Type::Beckmann;
  if (const scenes::Param* p = n.find("distribution")) {
    const std::string d = n.get_string("distribution");
    if (d == "ggx") type = Microfacet::Type::GGX;
    else if (d != "beckmann")
      n.fail(*p, "unknown microfacet distribution '" + d + "'; expected \"beckmann\" or \"ggx\"");
  }
  auto roughness = [&](const char* key) {
    const scenes::Param* p = n.find(key);
    const double v = n.get_float(key);
    if (!(v >= 0) || !std::isfinite(v))
      n.fail(*p, std::string("'") + key + "' must be a finite roughness >= 0");
    return v;
  };
  double au = 0.1, av = 0.1;
  const bool has_u = n.has("alpha_u"), has_v = n.has("alpha_v");
  if (n.has("alpha")) {
    if (has_u || has_v) n.fail(*n.find(has_u ? "alpha_u" : "alpha_v"), "give either 'alpha' or 'alpha_u' and 'alpha_v', not both");
    au = av = roughness("alpha");
  } else if (has_u || has_v) {
    if (!(has_u && has_v))
      n.fail(*n.find(has_u ? "alpha_u" : "alpha_v"), "anisotropic roughness needs both 'alpha_u' and 'alpha_v'");
    au = roughness("alpha_u");
    av = roughness("alpha_v");
  }
  const bool visible = n.get_boolean("sample_visible", true);
  return Microfacet(type, au, av, visible);
}

// ---- Conductor materials ----------------------------------------------------
// Complex IOR in linear RGB (Rec. 709 primaries) of the conductor presets
// Mitsuba names, from the spectral data Mitsuba ships (data/ior/*.eta.spd,
// *.k.spd; mostly Palik's Handbook of Optical Constants) as converted to RGB
// by the Tungsten renderer (tunabrain/tungsten, src/core/bsdfs/
// ComplexIorData.hpp; its Cu value (0.2004, 0.9240, 1.1022) / (3.9129,
// 2.4528, 2.1422) is the one commonly quoted for Mitsuba 0.5's RGB mode).
// Rounded to 4 digits; tiny negative k of the fits clamped to 0. AlSb is left
// out: its RGB fit has a negative eta.
namespace {
struct ConductorIor {
  double eta[3], k[3];
};
const std::map<std::string, ConductorIor> kConductors = {
    {"a-C", {{2.9441, 2.2272, 1.9682}, {0.8874, 0.7993, 0.8153}}},
    {"Ag", {{0.1553, 0.1167, 0.1384}, {4.8283, 3.1222, 2.1470}}},
    {"Al", {{1.6575, 0.8804, 0.5212}, {9.2239, 6.2695, 4.8370}}},
    {"AlAs", {{3.6051, 3.2329, 2.2176}, {0.0007, 0.0, 0.0074}}},
    {"Au", {{0.1431, 0.3750, 1.4425}, {3.9832, 2.3857, 1.6032}}},
    {"Be", {{4.1851, 3.1851, 2.7841}, {3.8354, 3.0101, 2.8690}}},
    {"Cr", {{4.3697, 2.9167, 1.6547}, {5.2064, 4.2314, 3.7549}}},
    {"CsI", {{2.1449, 1.7023, 1.6624}, {0.0, 0.0, 0.0}}},
    {"Cu", {{0.2004, 0.9240, 1.1022}, {3.9129, 2.4528, 2.1422}}},
    {"Cu2O", {{3.5493, 2.9521, 2.7369}, {0.1132, 0.1947, 0.6002}}},
    {"CuO", {{3.2454, 2.4496, 2.1974}, {0.5203, 0.5707, 0.7172}}},
    {"d-C", {{2.7113, 2.3186, 2.2289}, {0.0, 0.0, 0.0}}},
    {"Hg", {{2.3989, 1.4400, 0.9096}, {6.3276, 4.3719, 3.4218}}},
    {"HgTe", {{4.7795, 3.2310, 2.6600}, {1.6320, 1.5808, 1.7296}}},
    {"Ir", {{3.0864, 2.0822, 1.6179}, {5.5922, 4.0672, 3.2673}}},
    {"K", {{0.0640, 0.0464, 0.0382}, {2.1042, 1.3489, 0.9132}}},
    {"Li", {{0.2658, 0.1956, 0.2209}, {3.5402, 2.3111, 1.6686}}},
    {"MgO", {{2.0896, 1.6507, 1.5949}, {0.0, 0.0, 0.0}}},
    {"Mo", {{4.4837, 3.5255, 2.7761}, {4.1111, 3.4209, 3.1506}}},
    {"Na_palik", {{0.0603, 0.0561, 0.0620}, {3.1793, 2.1125, 1.5791}}},
    {"Nb", {{3.4201, 2.7902, 2.3956}, {3.4414, 2.7376, 2.5799}}},
    {"Ni_palik", {{2.3673, 1.6634, 1.4671}, {4.4988, 3.0502, 2.3454}}},
    {"Rh", {{2.5858, 1.8602, 1.5544}, {6.7823, 4.7030, 3.9761}}},
    {"Se", {{4.0593, 2.8427, 2.8208}, {0.7544, 0.6385, 0.5216}}},
    {"SiC", {{3.1723, 2.5260, 2.4794}, {0.0, 0.0, 0.0}}},
    {"SnTe", {{4.5252, 1.9812, 1.2817}, {0.0, 0.0, 0.0}}},
    {"Ta", {{2.0626, 2.3931, 2.6281}, {2.4080, 1.7414, 1.9470}}},
    {"Te", {{7.3908, 4.4821, 2.6371}, {3.2561, 3.5274, 3.2922}}},
    {"ThF4", {{1.8307, 1.4422, 1.3876}, {0.0, 0.0, 0.0}}},
    {"TiC", {{3.7005, 2.8374, 2.5823}, {3.2657, 2.3516, 2.1728}}},
    {"TiN", {{1.6485, 1.1504, 1.3798}, {3.3685, 1.9435, 1.1020}}},
    {"TiO2", {{3.4566, 2.8017, 2.9051}, {0.0001, 0.0, 0.0006}}},
    {"VC", {{3.6576, 2.7527, 2.5327}, {3.0684, 2.1987, 1.9632}}},
    {"VN", {{2.8656, 2.1192, 1.9401}, {3.0323, 2.0561, 1.6163}}},
    {"V_palik", {{4.2775, 3.5132, 2.7611}, {3.4912, 2.8894, 3.1117}}},
    {"W", {{4.3707, 3.3003, 2.9983}, {3.5007, 2.6049, 2.2732}}},
};
}  // namespace

bool conductor_material(const std::string& name, Color* eta, Color* k) {
  const auto it = kConductors.find(name);
  if (it == kConductors.end()) return false;
  *eta = Color(it->second.eta[0], it->second.eta[1], it->second.eta[2]);
  *k = Color(it->second.k[0], it->second.k[1], it->second.k[2]);
  return true;
}

std::string conductor_material_names() {
  std::string s = "none";
  for (const auto& [name, ior] : kConductors) s += ", " + name;
  return s;
}

void parse_conductor_ior(const scenes::SceneNode& n, bool* perfect, Color* eta, Color* k) {
  const bool has_ior = n.has("eta") || n.has("k");
  const scenes::Param* mp = n.find("material");
  const std::string material = mp ? n.get_string("material") : "none";
  if (has_ior) {
    // Mitsuba 3: eta / k only with material "none" (or none given); an
    // absent one of the two takes Mitsuba's default (eta 0, k 1).
    if (material != "none") n.fail(*mp, "give either 'material' or 'eta'/'k', not both");
    *eta = n.get_rgb("eta", Vec3::Zero()).array();
    *k = n.get_rgb("k", Vec3::Ones()).array();
    for (const char* key : {"eta", "k"})
      if (const scenes::Param* p = n.find(key); p && ((key[0] == 'e' ? *eta : *k) < 0).any())
        n.fail(*p, std::string("'") + key + "' must be >= 0 (a conductor's complex IOR is eta + i k)");
    *perfect = false;
    return;
  }
  *perfect = material == "none";
  if (*perfect) {
    *eta = Color::Zero();
    *k = Color::Ones();
  } else if (!conductor_material(material, eta, k)) {
    n.fail(*mp, "unknown conductor material '" + material + "'; expected one of: " + conductor_material_names());
  }
}

}  // namespace lfsim::render
