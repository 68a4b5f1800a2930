// Fresnel terms and IOR parameters shared by the BSDF plugins (bsdfs/bsdfs.h).
#include <algorithm>
#include <cmath>
#include <map>
#include <string>

#include "bsdfs/bsdfs.h"

namespace lfsim::render {

double fresnel_conductor(double cos_i, double eta, double k) {
  // Exact unpolarised reflectance for a complex IOR (Born & Wolf), in the
  // form with a^2 + b^2 that avoids complex arithmetic.
  const double c2 = cos_i * cos_i, s2 = 1 - c2;
  const double eta2 = eta * eta, k2 = k * k;
  const double t0 = eta2 - k2 - s2;
  const double a2pb2 = std::sqrt(std::max(0.0, t0 * t0 + 4 * eta2 * k2));
  const double a = std::sqrt(std::max(0.0, 0.5 * (a2pb2 + t0)));
  const double t1 = a2pb2 + c2, t2 = 2 * cos_i * a;
  const double rs = (t1 - t2) / (t1 + t2);
  const double t3 = c2 * a2pb2 + s2 * s2, t4 = t2 * s2;
  const double rp = rs * (t3 - t4) / (t3 + t4);
  return 0.5 * (rs + rp);
}

double fresnel_dielectric(double cos_i, double eta, double* cos_t_out) {
  // eta: relative IOR of the far side over the side cos_i is measured on.
  const double e = cos_i >= 0 ? eta : 1.0 / eta;
  const double ci = std::abs(cos_i);
  const double s2t = (1 - ci * ci) / (e * e);
  if (s2t >= 1) {
    if (cos_t_out) *cos_t_out = 0;
    return 1.0;
  }
  const double ct = std::sqrt(1 - s2t);
  const double rs = (ci - e * ct) / (ci + e * ct);
  const double rp = (e * ci - ct) / (e * ci + ct);
  if (cos_t_out) *cos_t_out = cos_i >= 0 ? -ct : ct;
  return 0.5 * (rs * rs + rp * rp);
}

namespace {

// Mitsuba's IOR table (subset).
const std::map<std::string, double> kIor = {
    {"vacuum", 1.0},      {"helium", 1.000036}, {"hydrogen", 1.000132}, {"air", 1.000277},
    {"carbon dioxide", 1.00045}, {"water", 1.3330}, {"acetone", 1.36}, {"ethanol", 1.361},
    {"carbon tetrachloride", 1.461}, {"glycerol", 1.4729}, {"benzene", 1.501},
    {"silicone oil", 1.52045}, {"bromine", 1.661}, {"water ice", 1.31},
    {"fused quartz", 1.458}, {"pyrex", 1.470}, {"acrylic glass", 1.49},
    {"polypropylene", 1.49}, {"bk7", 1.5046}, {"sodium chloride", 1.544}, {"amber", 1.55},
    {"pet", 1.5750}, {"diamond", 2.419}};

}  // namespace

double read_ior(const scenes::SceneNode& n, const std::string& name, double def) {
  const scenes::Param* p = n.find(name);
  if (!p) return def;
  if (p->kind == scenes::ValueKind::String) {
    auto it = kIor.find(p->s);
    if (it == kIor.end()) {
      std::string known;
      for (const auto& [k, v] : kIor) known += (known.empty() ? "" : ", ") + k;
      n.fail(*p, "unknown IOR name '" + p->s + "'; expected a number or one of: " + known);
    }
    return it->second;
  }
  const double v = n.get_float(name);
  if (!(v > 0)) n.fail(*p, "'" + name + "' must be a positive number");
  return v;
}

}  // namespace lfsim::render
