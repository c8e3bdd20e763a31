#include "segmap/common/printable.hpp"
#include "segmap/io/point_cloud2.hpp"

#include <cmath>
#include <cstring>
#include <optional>

#include "segmap/common/error.hpp"

namespace segmap::io {

namespace {

std::size_t type_size(std::uint8_t datatype) {
  switch (static_cast<PointFieldType>(datatype)) {
    case PointFieldType::kInt8:
    case PointFieldType::kUint8: return 1;
    case PointFieldType::kInt16:
    case PointFieldType::kUint16: return 2;
    case PointFieldType::kInt32:
    case PointFieldType::kUint32:
    case PointFieldType::kFloat32: return 4;
    case PointFieldType::kFloat64: return 8;
  }
  return 0;
}

bool is_integer(std::uint8_t datatype) {
  const auto t = static_cast<PointFieldType>(datatype);
  return t != PointFieldType::kFloat32 && t != PointFieldType::kFloat64;
}

template <class T>
double load(const std::uint8_t* p) {
  T v;
  std::memcpy(&v, p, sizeof v);
  return static_cast<double>(v);
}

double read_value(const std::uint8_t* p, std::uint8_t datatype) {
  switch (static_cast<PointFieldType>(datatype)) {
    case PointFieldType::kInt8: return load<std::int8_t>(p);
    case PointFieldType::kUint8: return load<std::uint8_t>(p);
    case PointFieldType::kInt16: return load<std::int16_t>(p);
    case PointFieldType::kUint16: return load<std::uint16_t>(p);
    case PointFieldType::kInt32: return load<std::int32_t>(p);
    case PointFieldType::kUint32: return load<std::uint32_t>(p);
    case PointFieldType::kFloat32: return load<float>(p);
    case PointFieldType::kFloat64: return load<double>(p);
  }
  return 0.0;
}


}  // namespace

RawScan decode_point_cloud2(const PointCloud2View& cloud, const std::string& where,
                            const PointCloud2Options& options) {
  auto fail = [&](const std::string& what) { throw InputError(where + ": " + what); };
  if (cloud.is_bigendian) fail("big-endian PointCloud2 data is not supported");
  const std::size_t n = static_cast<std::size_t>(cloud.height) * cloud.width;
  if (n > 0 && cloud.point_step == 0) fail("point_step is 0");
  if (static_cast<std::uint64_t>(cloud.row_step) < static_cast<std::uint64_t>(cloud.width) * cloud.point_step)
    fail("row_step " + std::to_string(cloud.row_step) + " is less than width " + std::to_string(cloud.width) +
         " x point_step " + std::to_string(cloud.point_step));
  if (static_cast<std::uint64_t>(cloud.data_size) != static_cast<std::uint64_t>(cloud.height) * cloud.row_step)
    fail("data holds " + std::to_string(cloud.data_size) + " bytes, not height " + std::to_string(cloud.height) +
         " x row_step " + std::to_string(cloud.row_step));
  if (cloud.data_size > 0 && cloud.data == nullptr) fail("no data");

  auto find = [&](const std::string& name) -> std::optional<PointField2> {
    for (const PointField2& f : cloud.fields)
      if (f.name == name) {
        const std::size_t size = type_size(f.datatype);
        if (size == 0) fail("field '" + printable(name) + "' has unknown datatype " + std::to_string(f.datatype));
        if (f.count < 1) fail("field '" + printable(name) + "' has count 0");
        if (static_cast<std::uint64_t>(f.offset) + size > cloud.point_step)
          fail("field '" + printable(name) + "' (offset " + std::to_string(f.offset) + ", " + std::to_string(size) +
               " bytes) ends beyond point_step " + std::to_string(cloud.point_step));
        return f;
      }
    return std::nullopt;
  };
  const auto x = find("x"), y = find("y"), z = find("z");
  for (const auto& [field, name] : {std::pair{&x, "x"}, std::pair{&y, "y"}, std::pair{&z, "z"}})
    if (!*field) {
      std::string have;
      for (const PointField2& f : cloud.fields) have += (have.empty() ? "" : " ") + printable(f.name);
      fail("no '" + std::string(name) + "' field (fields: " + (have.empty() ? "none" : have) + ")");
    }
  const auto intensity = find("intensity");
  std::optional<PointField2> time;
  for (const std::string& name : point_time_field_names())
    if ((time = find(name))) break;

  double time_scale = 1.0;
  if (time) {
    const std::string& u = options.time_unit;
    if (u == "auto") time_scale = is_integer(time->datatype) ? 1e-9 : 1.0;
    else if (u == "s") time_scale = 1.0;
    else if (u == "ms") time_scale = 1e-3;
    else if (u == "us") time_scale = 1e-6;
    else if (u == "ns") time_scale = 1e-9;
    else throw ConfigError("time_unit '" + printable(u) + "' is not one of: auto s ms us ns");
  }

  RawScan out;
  out.no_intensity = !intensity;
  out.points.resize(n);
  if (time) out.point_times.resize(n);
  // Absolute times (seconds since 1970) are made relative to the stamp, in double, before they become
  // float; offsets are kept as they are.
  constexpr double kAbsoluteAboveS = 1e6;
  double t_origin = 0.0;
  bool origin_known = false;
  std::size_t k = 0;
  for (std::uint32_t r = 0; r < cloud.height; ++r) {
    const std::uint8_t* row = cloud.data + static_cast<std::size_t>(r) * cloud.row_step;
    for (std::uint32_t c = 0; c < cloud.width; ++c, ++k) {
      const std::uint8_t* p = row + static_cast<std::size_t>(c) * cloud.point_step;
      PointXYZI& q = out.points[k];
      q.x = static_cast<float>(read_value(p + x->offset, x->datatype));
      q.y = static_cast<float>(read_value(p + y->offset, y->datatype));
      q.z = static_cast<float>(read_value(p + z->offset, z->datatype));
      q.intensity = intensity ? static_cast<float>(read_value(p + intensity->offset, intensity->datatype)) : 0.0f;
      if (time) {
        const double t = read_value(p + time->offset, time->datatype) * time_scale;
        if (!origin_known) {
          if (std::abs(t) > kAbsoluteAboveS) t_origin = std::isfinite(options.stamp_s) ? options.stamp_s : t;
          origin_known = true;
        }
        out.point_times[k] = static_cast<float>(t - t_origin);
      }
    }
  }
  return out;
}

EncodedPointCloud2 encode_point_cloud2(const PointCloud& points, const std::vector<float>& point_times) {
  if (!point_times.empty() && point_times.size() != points.size())
    throw std::invalid_argument("encode_point_cloud2: " + std::to_string(point_times.size()) + " point times for " +
                                std::to_string(points.size()) + " points");
  EncodedPointCloud2 out;
  const auto f32 = static_cast<std::uint8_t>(PointFieldType::kFloat32);
  out.fields = {{"x", 0, f32, 1}, {"y", 4, f32, 1}, {"z", 8, f32, 1}, {"intensity", 12, f32, 1}};
  out.point_step = 16;
  if (!point_times.empty()) {
    out.fields.push_back({"time", 16, f32, 1});
    out.point_step = 20;
  }
  out.data.resize(points.size() * out.point_step);
  for (std::size_t i = 0; i < points.size(); ++i) {
    std::uint8_t* p = out.data.data() + i * out.point_step;
    std::memcpy(p, &points[i], 16);
    if (!point_times.empty()) std::memcpy(p + 16, &point_times[i], 4);
  }
  return out;
}

}  // namespace segmap::io
