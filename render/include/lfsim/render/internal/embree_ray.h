// Rays handed to Embree's single-ray calls, written as Embree reads them.
#pragma once

#include <bit>
#include <cmath>
#include <cstddef>
#include <limits>

#include <embree3/rtcore.h>
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "lfsim/render/types.h"

namespace lfsim::render {

// A ray as Embree takes it (Scene::intersect and occluded, the aov pass),
// written 16 bytes at a time: Embree loads a ray as 16-byte vectors, and a
// load that spans several smaller stores still in flight waits for them to
// reach the cache instead of being forwarded. ray.id and the hit's other
// fields are not read.
inline void set_embree_ray(RTCRayHit& rh, const Ray& r) {
  static_assert(RTC_INVALID_GEOMETRY_ID == ~0u && RTC_MAX_INSTANCE_LEVEL_COUNT == 1);
  static_assert(sizeof(RTCRay) == 48 && sizeof(RTCHit) == 32 && offsetof(RTCRay, tnear) == 12 &&
                offsetof(RTCRay, time) == 28 && offsetof(RTCRay, flags) == 44 && offsetof(RTCHit, instID) == 28);
  const float tfar = std::isinf(r.tmax) ? std::numeric_limits<float>::infinity() : static_cast<float>(r.tmax);
#if defined(__SSE2__)
  _mm_store_ps(&rh.ray.org_x, _mm_setr_ps(static_cast<float>(r.o.x()), static_cast<float>(r.o.y()),
                                          static_cast<float>(r.o.z()), static_cast<float>(r.tmin)));
  _mm_store_ps(&rh.ray.dir_x, _mm_setr_ps(static_cast<float>(r.d.x()), static_cast<float>(r.d.y()),
                                          static_cast<float>(r.d.z()), 0.f));
  _mm_store_si128(reinterpret_cast<__m128i*>(&rh.ray.tfar),
                  _mm_setr_epi32(std::bit_cast<int>(tfar), -1, 0, 0));  // tfar, mask, id, flags
  _mm_store_si128(reinterpret_cast<__m128i*>(&rh.hit.v),
                  _mm_setr_epi32(0, 0, -1, -1));  // v, primID, geomID, instID[0] (both invalid)
  _mm_store_ps(&rh.hit.Ng_x, _mm_setzero_ps());
#else
  rh = RTCRayHit{};
  rh.ray.org_x = static_cast<float>(r.o.x());
  rh.ray.org_y = static_cast<float>(r.o.y());
  rh.ray.org_z = static_cast<float>(r.o.z());
  rh.ray.dir_x = static_cast<float>(r.d.x());
  rh.ray.dir_y = static_cast<float>(r.d.y());
  rh.ray.dir_z = static_cast<float>(r.d.z());
  rh.ray.tnear = static_cast<float>(r.tmin);
  rh.ray.tfar = tfar;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
#endif
}

// Lane k of a packet's rays (written as rtcIntersect16 reads them) as a
// single ray: the same floats.
inline void set_embree_ray(RTCRayHit& rh, const RTCRay16& r, int k) {
#if defined(__SSE2__)
  _mm_store_ps(&rh.ray.org_x, _mm_setr_ps(r.org_x[k], r.org_y[k], r.org_z[k], r.tnear[k]));
  _mm_store_ps(&rh.ray.dir_x, _mm_setr_ps(r.dir_x[k], r.dir_y[k], r.dir_z[k], 0.f));
  _mm_store_si128(reinterpret_cast<__m128i*>(&rh.ray.tfar),
                  _mm_setr_epi32(std::bit_cast<int>(r.tfar[k]), -1, 0, 0));  // tfar, mask, id, flags
  _mm_store_si128(reinterpret_cast<__m128i*>(&rh.hit.v), _mm_setr_epi32(0, 0, -1, -1));
  _mm_store_ps(&rh.hit.Ng_x, _mm_setzero_ps());
#else
  rh = RTCRayHit{};
  rh.ray.org_x = r.org_x[k];
  rh.ray.org_y = r.org_y[k];
  rh.ray.org_z = r.org_z[k];
  rh.ray.dir_x = r.dir_x[k];
  rh.ray.dir_y = r.dir_y[k];
  rh.ray.dir_z = r.dir_z[k];
  rh.ray.tnear = r.tnear[k];
  rh.ray.tfar = r.tfar[k];
  rh.ray.mask = 0xFFFFFFFFu;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
#endif
}

// The same for rtcOccluded1 (no hit record).
inline void set_embree_ray(RTCRay& ray, const Ray& r) {
  const float tfar = std::isinf(r.tmax) ? std::numeric_limits<float>::infinity() : static_cast<float>(r.tmax);
#if defined(__SSE2__)
  _mm_store_ps(&ray.org_x, _mm_setr_ps(static_cast<float>(r.o.x()), static_cast<float>(r.o.y()),
                                       static_cast<float>(r.o.z()), static_cast<float>(r.tmin)));
  _mm_store_ps(&ray.dir_x, _mm_setr_ps(static_cast<float>(r.d.x()), static_cast<float>(r.d.y()),
                                       static_cast<float>(r.d.z()), 0.f));
  _mm_store_si128(reinterpret_cast<__m128i*>(&ray.tfar),
                  _mm_setr_epi32(std::bit_cast<int>(tfar), -1, 0, 0));  // tfar, mask, id, flags
#else
  ray = RTCRay{};
  ray.org_x = static_cast<float>(r.o.x());
  ray.org_y = static_cast<float>(r.o.y());
  ray.org_z = static_cast<float>(r.o.z());
  ray.dir_x = static_cast<float>(r.d.x());
  ray.dir_y = static_cast<float>(r.d.y());
  ray.dir_z = static_cast<float>(r.d.z());
  ray.tnear = static_cast<float>(r.tmin);
  ray.tfar = tfar;
  ray.mask = 0xFFFFFFFFu;
#endif
}

}  // namespace lfsim::render
