#include "segmap/sim/ray_caster.hpp"

#include <cmath>
#include <cstring>
#include <string>

#include <embree3/rtcore.h>
#include <pmmintrin.h>
#include <xmmintrin.h>

#include "segmap/common/error.hpp"
#include "segmap/sim/random.hpp"

namespace segmap::sim {

void enable_ftz_daz() {
  _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
  _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
}

struct RayCaster::Impl {
  RTCDevice device = nullptr;
  RTCScene top = nullptr;
  RTCScene layer[kLayers] = {};
  RTCGeometry instance[kLayers] = {};
  bool has_geometry[kLayers] = {};
};

namespace {

[[noreturn]] void fail(RTCDevice device, const char* what) {
  throw Error(std::string("Embree: ") + what + " failed (error " + std::to_string(static_cast<int>(rtcGetDeviceError(device))) + ")");
}

}  // namespace

RayCaster::RayCaster() : impl_(std::make_unique<Impl>()) {
  enable_ftz_daz();
  // One build thread: builds are then reproducible, and the 2-core machine's second core
  // stays with the tracing.
  impl_->device = rtcNewDevice("threads=1");
  if (!impl_->device) throw Error("Embree: cannot create a device");
  impl_->top = rtcNewScene(impl_->device);
  rtcSetSceneFlags(impl_->top, RTC_SCENE_FLAG_ROBUST);
  const float identity[12] = {1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0};
  for (unsigned l = 0; l < kLayers; ++l) {
    impl_->layer[l] = rtcNewScene(impl_->device);
    rtcSetSceneFlags(impl_->layer[l], RTC_SCENE_FLAG_ROBUST);
    // Static town: best BVH (built once). Parked cars: rebuilt every epoch, traversed by every
    // ray, so a medium build pays off. Moving cars: rebuilt every scan, a handful of triangles.
    rtcSetSceneBuildQuality(impl_->layer[l], l == 0 ? RTC_BUILD_QUALITY_HIGH : l == 1 ? RTC_BUILD_QUALITY_MEDIUM : RTC_BUILD_QUALITY_LOW);
    rtcCommitScene(impl_->layer[l]);
    RTCGeometry inst = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_INSTANCE);
    rtcSetGeometryInstancedScene(inst, impl_->layer[l]);
    rtcSetGeometryTransform(inst, 0, RTC_FORMAT_FLOAT3X4_COLUMN_MAJOR, identity);
    rtcSetGeometryMask(inst, 0xFFFFFFFFu);
    rtcCommitGeometry(inst);
    rtcAttachGeometryByID(impl_->top, inst, l);
    rtcDisableGeometry(inst);
    impl_->instance[l] = inst;
  }
  rtcCommitScene(impl_->top);
}

RayCaster::~RayCaster() {
  for (unsigned l = 0; l < kLayers; ++l) {
    rtcReleaseGeometry(impl_->instance[l]);
    rtcReleaseScene(impl_->layer[l]);
  }
  rtcReleaseScene(impl_->top);
  rtcReleaseDevice(impl_->device);
}

void RayCaster::set_layer(unsigned l, const Mesh& mesh) {
  if (l >= kLayers) throw Error("RayCaster: no layer " + std::to_string(l));
  RTCScene scene = impl_->layer[l];
  if (impl_->has_geometry[l]) {
    rtcDetachGeometry(scene, 0);
    impl_->has_geometry[l] = false;
  }
  if (!mesh.triangles.empty()) {
    RTCGeometry g = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_TRIANGLE);
    auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                          3 * sizeof(float), mesh.vertices.size()));
    auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                               3 * sizeof(unsigned), mesh.triangles.size()));
    if (!v || !idx) fail(impl_->device, "allocating a geometry buffer");
    for (std::size_t i = 0; i < mesh.vertices.size(); ++i) std::memcpy(v + 3 * i, mesh.vertices[i].data(), 3 * sizeof(float));
    for (std::size_t i = 0; i < mesh.triangles.size(); ++i)
      for (int k = 0; k < 3; ++k) idx[3 * i + static_cast<std::size_t>(k)] = static_cast<unsigned>(mesh.triangles[i][k]);
    rtcSetGeometryMask(g, 0xFFFFFFFFu);
    rtcCommitGeometry(g);
    rtcAttachGeometryByID(scene, g, 0);
    rtcReleaseGeometry(g);
    impl_->has_geometry[l] = true;
  }
  rtcCommitScene(scene);
  if (impl_->has_geometry[l]) rtcEnableGeometry(impl_->instance[l]);
  else rtcDisableGeometry(impl_->instance[l]);
  rtcCommitGeometry(impl_->instance[l]);
}

void RayCaster::commit() {
  rtcCommitScene(impl_->top);
  if (rtcGetDeviceError(impl_->device) != RTC_ERROR_NONE) fail(impl_->device, "committing the scene");
}

void RayCaster::cast(const Eigen::Vector3f& o, const float* dx, const float* dy, const float* dz, std::size_t n,
                     float tnear, float tfar, RayHit* hits) const {
  cast_packets(o, nullptr, nullptr, nullptr, dx, dy, dz, n, tnear, tfar, hits);
}

void RayCaster::cast(const float* ox, const float* oy, const float* oz, const float* dx, const float* dy,
                     const float* dz, std::size_t n, float tnear, float tfar, RayHit* hits) const {
  cast_packets(Eigen::Vector3f::Zero(), ox, oy, oz, dx, dy, dz, n, tnear, tfar, hits);
}

void RayCaster::cast_packets(const Eigen::Vector3f& o, const float* ox, const float* oy, const float* oz,
                             const float* dx, const float* dy, const float* dz, std::size_t n, float tnear,
                             float tfar, RayHit* hits) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(64) RTCRayHit16 rh;
  alignas(64) int valid[16];
  for (std::size_t base = 0; base < n; base += 16) {
    const std::size_t m = std::min<std::size_t>(16, n - base);
    for (std::size_t i = 0; i < 16; ++i) {
      const std::size_t r = base + (i < m ? i : 0);
      valid[i] = i < m ? -1 : 0;
      rh.ray.org_x[i] = ox ? ox[r] : o.x();
      rh.ray.org_y[i] = ox ? oy[r] : o.y();
      rh.ray.org_z[i] = ox ? oz[r] : o.z();
      rh.ray.dir_x[i] = dx[r];
      rh.ray.dir_y[i] = dy[r];
      rh.ray.dir_z[i] = dz[r];
      rh.ray.tnear[i] = tnear;
      rh.ray.tfar[i] = tfar;
      rh.ray.time[i] = 0.f;
      rh.ray.mask[i] = 0xFFFFFFFFu;
      rh.ray.id[i] = static_cast<unsigned>(i);
      rh.ray.flags[i] = 0;
      rh.hit.geomID[i] = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0][i] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect16(valid, impl_->top, &ctx, &rh);
    for (std::size_t i = 0; i < m; ++i) {
      RayHit& h = hits[base + i];
      if (rh.hit.geomID[i] == RTC_INVALID_GEOMETRY_ID) {
        h = RayHit{};
        continue;
      }
      const float nx = rh.hit.Ng_x[i], ny = rh.hit.Ng_y[i], nz = rh.hit.Ng_z[i];
      const float nn = std::sqrt(nx * nx + ny * ny + nz * nz);
      h.t = rh.ray.tfar[i];
      h.cos_incidence = nn > 0 ? std::abs(nx * rh.ray.dir_x[i] + ny * rh.ray.dir_y[i] + nz * rh.ray.dir_z[i]) / nn : 0.f;
      h.layer = rh.hit.instID[0][i];
      h.primitive = rh.hit.primID[i];
    }
  }
}

RayHit RayCaster::cast_one(const Eigen::Vector3f& o, const Eigen::Vector3f& d, float tnear, float tfar) const {
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  RTCRayHit rh;
  rh.ray.org_x = o.x();
  rh.ray.org_y = o.y();
  rh.ray.org_z = o.z();
  rh.ray.dir_x = d.x();
  rh.ray.dir_y = d.y();
  rh.ray.dir_z = d.z();
  rh.ray.tnear = tnear;
  rh.ray.tfar = tfar;
  rh.ray.time = 0.f;
  rh.ray.mask = 0xFFFFFFFFu;
  rh.ray.id = 0;
  rh.ray.flags = 0;
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(impl_->top, &ctx, &rh);
  RayHit h;
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) return h;
  const float nn = std::sqrt(rh.hit.Ng_x * rh.hit.Ng_x + rh.hit.Ng_y * rh.hit.Ng_y + rh.hit.Ng_z * rh.hit.Ng_z);
  h.t = rh.ray.tfar;
  h.cos_incidence = nn > 0 ? std::abs(rh.hit.Ng_x * d.x() + rh.hit.Ng_y * d.y() + rh.hit.Ng_z * d.z()) / nn : 0.f;
  h.layer = rh.hit.instID[0];
  h.primitive = rh.hit.primID;
  return h;
}

bool passes_through(std::uint64_t key, std::uint32_t ray, int crossing, float transmission) {
  const std::uint64_t h = mix64(hash_of(key, 0x7a55, ray) + static_cast<std::uint64_t>(crossing));
  return unit_from_hash(h) < static_cast<double>(transmission);
}

}  // namespace segmap::sim
