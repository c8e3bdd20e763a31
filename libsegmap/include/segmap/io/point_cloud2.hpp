#pragma once
// Decoding and encoding the point layout of ROS's sensor_msgs/PointCloud2 without ROS: fields are
// found by name, of whatever datatype the message declares. The bag reader (segmap_rosbag) and the
// ROS node hand the message's fields and bytes here, so that the layout rules live in one place
// and are tested without ROS installed.

#include <cstddef>
#include <cstdint>
#include <limits>
#include <string>
#include <vector>

#include "segmap/common/input_policy.hpp"
#include "segmap/io/scan_source.hpp"

namespace segmap::io {

/// What a point cloud (a PCD or PLY file, a PointCloud2 message) must satisfy, checked by io::decode_point_cloud2 and the PCD/PLY reader (policy::Invariant).
inline constexpr policy::Invariant kPointCloudInvariants[] = {
    {"cloud.readable", "the file parses as PCD or PLY", policy::Treatment::Error, "corrupt|unreadable", "io::read_point_cloud_scan"},
    {"cloud.xyz", "it has fields `x`, `y` and `z`", policy::Treatment::Error, "no field", "io::decode_point_cloud2"},
    {"cloud.layout", "every field lies inside the point, of a known datatype, little-endian; the data is height x row_step bytes", policy::Treatment::Error, "beyond the point|datatype|big-endian|bytes, not height|corrupt", "io::decode_point_cloud2"},
    {"cloud.finite", "its points are finite", policy::Treatment::Counted, "non-finite returns dropped|have no finite return", "io::KittiSequence::read_scan (as for a .bin scan)"},
};

/// sensor_msgs/PointField's datatype constants.
enum class PointFieldType : std::uint8_t {
  kInt8 = 1, kUint8 = 2, kInt16 = 3, kUint16 = 4, kInt32 = 5, kUint32 = 6, kFloat32 = 7, kFloat64 = 8
};

struct PointField2 {
  std::string name;
  std::uint32_t offset = 0;
  std::uint8_t datatype = 0;  ///< a PointFieldType value
  std::uint32_t count = 1;
};

/// A PointCloud2 message's layout and bytes (the bytes are not owned).
struct PointCloud2View {
  std::uint32_t height = 1, width = 0, point_step = 0, row_step = 0;
  bool is_bigendian = false;
  std::vector<PointField2> fields;
  const std::uint8_t* data = nullptr;
  std::size_t data_size = 0;
};

/// How the fields are read.
struct PointCloud2Options {
  /// Unit of the per-point time field: auto (an integer field is in nanoseconds, a floating-point one
  /// in seconds: Ouster's and Livox's t / offset_time against Velodyne's time), s, ms, us or ns.
  std::string time_unit = "auto";
  /// The cloud's header stamp in seconds (NaN: unknown). Per-point times are returned relative to
  /// it: as they are when they are offsets (every driver's time / t / offset_time), minus the stamp
  /// when they are absolute (above 1e6 s once in seconds: Hesai's timestamp, seconds since 1970),
  /// or, absolute without a stamp, minus the first point's.
  double stamp_s = std::numeric_limits<double>::quiet_NaN();
};

/// Names tried, in order, for the per-point time (the first present is used).
inline const std::vector<std::string>& point_time_field_names() {
  static const std::vector<std::string> names{"time", "t", "timestamp", "time_stamp", "offset_time"};
  return names;
}

/// The points of a PointCloud2: x, y, z required (any numeric datatype, count 1), intensity when
/// present (else 0 and RawScan::no_intensity), per-point time when one of point_time_field_names()
/// is present (RawScan::point_times, seconds relative to options.stamp_s, see there). Throws InputError starting with `where` on a missing
/// x/y/z (naming it), a field beyond point_step, an unknown datatype, big-endian data on this
/// little-endian machine, a data size that is not height * row_step, or a row_step below
/// width * point_step. Non-finite values are passed on (the sequence reader drops and counts them).
RawScan decode_point_cloud2(const PointCloud2View& cloud, const std::string& where,
                            const PointCloud2Options& options = {});

/// The layout segmap writes (segmap-convert, the node): x y z intensity as float32, then, when
/// `point_times` is not empty, time as float32 seconds; dense, one row, little-endian.
struct EncodedPointCloud2 {
  std::vector<PointField2> fields;
  std::uint32_t point_step = 0;
  std::vector<std::uint8_t> data;
};
EncodedPointCloud2 encode_point_cloud2(const PointCloud& points, const std::vector<float>& point_times = {});

}  // namespace segmap::io
