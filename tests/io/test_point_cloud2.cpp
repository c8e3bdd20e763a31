// The ROS-free PointCloud2 decoder and encoder (io/point_cloud2.hpp): every datatype, padding, the
// per-point time field in its units, and every refused layout. The oracle is the values the test
// lays into the bytes itself.

#include <cmath>
#include <cstring>
#include <limits>
#include <random>
#include <stdexcept>
#include <string>
#include <vector>

#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/io/point_cloud2.hpp"

using namespace segmap;
using namespace segmap::io;
using Catch::Matchers::Contains;

namespace {

using FT = PointFieldType;

std::uint8_t dt(FT t) { return static_cast<std::uint8_t>(t); }

/// Writes `v` at `p` as the datatype `t`.
void put(std::uint8_t* p, FT t, double v) {
  auto store = [p](auto x) { std::memcpy(p, &x, sizeof x); };
  switch (t) {
    case FT::kInt8: store(static_cast<std::int8_t>(v)); break;
    case FT::kUint8: store(static_cast<std::uint8_t>(v)); break;
    case FT::kInt16: store(static_cast<std::int16_t>(v)); break;
    case FT::kUint16: store(static_cast<std::uint16_t>(v)); break;
    case FT::kInt32: store(static_cast<std::int32_t>(v)); break;
    case FT::kUint32: store(static_cast<std::uint32_t>(v)); break;
    case FT::kFloat32: store(static_cast<float>(v)); break;
    case FT::kFloat64: store(v); break;
  }
}

/// A cloud whose bytes the test lays out: fields at given offsets, `height` rows of `width` points
/// at `point_step`, rows `row_step` apart; the padding holds 0xAB bytes.
struct Cloud {
  PointCloud2View view;
  std::vector<std::uint8_t> bytes;

  Cloud(std::uint32_t height, std::uint32_t width, std::uint32_t point_step, std::uint32_t row_step,
        std::vector<PointField2> fields) {
    view.height = height;
    view.width = width;
    view.point_step = point_step;
    view.row_step = row_step;
    view.fields = std::move(fields);
    bytes.assign(static_cast<std::size_t>(height) * row_step, 0xAB);
    view.data = bytes.data();
    view.data_size = bytes.size();
  }
  /// Sets field `name` of point (row r, column c).
  void set(std::uint32_t r, std::uint32_t c, const std::string& name, double v) {
    for (const PointField2& f : view.fields)
      if (f.name == name) {
        put(bytes.data() + static_cast<std::size_t>(r) * view.row_step + static_cast<std::size_t>(c) * view.point_step +
                f.offset,
            static_cast<FT>(f.datatype), v);
        return;
      }
    throw std::logic_error("no field " + name);
  }
};

std::string decode_error(const PointCloud2View& v, const PointCloud2Options& o = {}) {
  try {
    decode_point_cloud2(v, "drive.bag:/points message 3", o);
  } catch (const InputError& e) {
    return e.what();
  }
  FAIL("no InputError");
  return {};
}

}  // namespace

TEST_CASE("decode_point_cloud2 reads x y z of every datatype", "[point_cloud2]") {
  struct Case {
    FT type;
    std::uint32_t size;
    double a, b;  // two values exactly representable in the type
  };
  const std::vector<Case> cases{{FT::kInt8, 1, -7, 120},      {FT::kUint8, 1, 3, 250},
                                {FT::kInt16, 2, -3000, 31000}, {FT::kUint16, 2, 7, 65000},
                                {FT::kInt32, 4, -123456, 7654321}, {FT::kUint32, 4, 5, 4000000000.0},
                                {FT::kFloat32, 4, -1.25, 3.5e7}, {FT::kFloat64, 8, -0.1, 12345.678901234}};
  for (const Case& c : cases) {
    CAPTURE(static_cast<int>(c.type));
    Cloud cloud(1, 2, 3 * c.size + 1, 2 * (3 * c.size + 1),
                {{"x", 0, dt(c.type), 1}, {"y", c.size, dt(c.type), 1}, {"z", 2 * c.size, dt(c.type), 1}});
    cloud.set(0, 0, "x", c.a);
    cloud.set(0, 0, "y", c.b);
    cloud.set(0, 0, "z", c.a);
    cloud.set(0, 1, "x", c.b);
    cloud.set(0, 1, "y", c.a);
    cloud.set(0, 1, "z", c.b);
    const RawScan s = decode_point_cloud2(cloud.view, "test");
    REQUIRE(s.points.size() == 2);
    CHECK(s.points[0].x == static_cast<float>(c.a));
    CHECK(s.points[0].y == static_cast<float>(c.b));
    CHECK(s.points[0].z == static_cast<float>(c.a));
    CHECK(s.points[1].x == static_cast<float>(c.b));
    CHECK(s.points[1].y == static_cast<float>(c.a));
    CHECK(s.points[1].z == static_cast<float>(c.b));
    CHECK(s.no_intensity);
    CHECK(s.points[0].intensity == 0.0f);
    CHECK(s.point_times.empty());
  }
}

TEST_CASE("decode_point_cloud2 with float64 x y z, uint16 intensity, rows with padding", "[point_cloud2]") {
  // Ouster-like: x y z float64 at 0, 8, 16, a 4-byte gap, intensity uint16 at 28, point_step 32;
  // 3 rows of 5 points, each row padded by 24 bytes.
  const std::uint32_t H = 3, W = 5, step = 32, row = W * step + 24;
  Cloud cloud(H, W, step, row,
              {{"x", 0, dt(FT::kFloat64), 1},
               {"y", 8, dt(FT::kFloat64), 1},
               {"z", 16, dt(FT::kFloat64), 1},
               {"intensity", 28, dt(FT::kUint16), 1}});
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-80.0, 80.0);
  std::vector<std::array<double, 4>> expected;
  for (std::uint32_t r = 0; r < H; ++r)
    for (std::uint32_t c = 0; c < W; ++c) {
      const std::array<double, 4> v{u(rng), u(rng), u(rng), static_cast<double>(rng() % 65536)};
      cloud.set(r, c, "x", v[0]);
      cloud.set(r, c, "y", v[1]);
      cloud.set(r, c, "z", v[2]);
      cloud.set(r, c, "intensity", v[3]);
      expected.push_back(v);
    }
  const RawScan s = decode_point_cloud2(cloud.view, "test");
  REQUIRE(s.points.size() == H * W);
  CHECK_FALSE(s.no_intensity);
  for (std::size_t i = 0; i < expected.size(); ++i) {
    CAPTURE(i);
    CHECK(s.points[i].x == static_cast<float>(expected[i][0]));
    CHECK(s.points[i].y == static_cast<float>(expected[i][1]));
    CHECK(s.points[i].z == static_cast<float>(expected[i][2]));
    CHECK(s.points[i].intensity == static_cast<float>(expected[i][3]));
  }
}

TEST_CASE("decode_point_cloud2 per-point times in their units", "[point_cloud2]") {
  const std::vector<double> t_ns{1000, 26000, 51000, 99000123};  // nanoseconds

  SECTION("uint32 't' in nanoseconds (Ouster), auto") {
    Cloud cloud(1, 4, 16, 64, {{"x", 0, dt(FT::kFloat32), 1}, {"y", 4, dt(FT::kFloat32), 1},
                               {"z", 8, dt(FT::kFloat32), 1}, {"t", 12, dt(FT::kUint32), 1}});
    for (std::uint32_t i = 0; i < 4; ++i) cloud.set(0, i, "t", t_ns[i]);
    const RawScan s = decode_point_cloud2(cloud.view, "test");
    REQUIRE(s.point_times.size() == 4);
    for (std::size_t i = 0; i < 4; ++i) CHECK(s.point_times[i] == Approx(t_ns[i] * 1e-9).epsilon(1e-6));  // offsets kept
  }
  SECTION("float32 'time' in seconds (Velodyne), auto") {
    Cloud cloud(1, 4, 20, 80, {{"x", 0, dt(FT::kFloat32), 1}, {"y", 4, dt(FT::kFloat32), 1},
                               {"z", 8, dt(FT::kFloat32), 1}, {"intensity", 12, dt(FT::kFloat32), 1},
                               {"time", 16, dt(FT::kFloat32), 1}});
    const std::vector<float> t{-0.0999f, -0.05f, 0.0f, 0.0013f};
    for (std::uint32_t i = 0; i < 4; ++i) cloud.set(0, i, "time", t[i]);
    const RawScan s = decode_point_cloud2(cloud.view, "test");
    REQUIRE(s.point_times.size() == 4);
    for (std::size_t i = 0; i < 4; ++i) CHECK(s.point_times[i] == t[i]);  // relative to the stamp already
  }
  SECTION("float64 'timestamp' in absolute seconds (Hesai) keeps its differences") {
    Cloud cloud(1, 4, 24, 96, {{"x", 0, dt(FT::kFloat32), 1}, {"y", 4, dt(FT::kFloat32), 1},
                               {"z", 8, dt(FT::kFloat32), 1}, {"timestamp", 16, dt(FT::kFloat64), 1}});
    for (std::uint32_t i = 0; i < 4; ++i) cloud.set(0, i, "timestamp", 1.7e9 + t_ns[i] * 1e-9);
    // Without a stamp: relative to the first point.
    const RawScan s = decode_point_cloud2(cloud.view, "test");
    REQUIRE(s.point_times.size() == 4);
    for (std::size_t i = 0; i < 4; ++i) CHECK(s.point_times[i] == Approx((t_ns[i] - t_ns[0]) * 1e-9).margin(1e-6).epsilon(0));
    // With the message's stamp: relative to it.
    PointCloud2Options o;
    o.stamp_s = 1.7e9 + 0.05;
    const RawScan r = decode_point_cloud2(cloud.view, "test", o);
    for (std::size_t i = 0; i < 4; ++i) CHECK(r.point_times[i] == Approx(t_ns[i] * 1e-9 - 0.05).margin(1e-6).epsilon(0));
  }
  SECTION("time_unit us on a uint32 'offset_time'") {
    Cloud cloud(1, 4, 16, 64, {{"x", 0, dt(FT::kFloat32), 1}, {"y", 4, dt(FT::kFloat32), 1},
                               {"z", 8, dt(FT::kFloat32), 1}, {"offset_time", 12, dt(FT::kUint32), 1}});
    for (std::uint32_t i = 0; i < 4; ++i) cloud.set(0, i, "offset_time", 100.0 * i);
    PointCloud2Options o;
    o.time_unit = "us";
    const RawScan s = decode_point_cloud2(cloud.view, "test", o);
    REQUIRE(s.point_times.size() == 4);
    for (std::size_t i = 0; i < 4; ++i) CHECK(s.point_times[i] == static_cast<float>(100.0 * i * 1e-6));
    o.time_unit = "minutes";
    CHECK_THROWS_AS(decode_point_cloud2(cloud.view, "test", o), ConfigError);
  }
  SECTION("'time' is preferred over 't'") {
    Cloud cloud(1, 2, 20, 40, {{"x", 0, dt(FT::kFloat32), 1}, {"y", 4, dt(FT::kFloat32), 1},
                               {"z", 8, dt(FT::kFloat32), 1}, {"t", 12, dt(FT::kUint32), 1},
                               {"time", 16, dt(FT::kFloat32), 1}});
    cloud.set(0, 0, "t", 0);
    cloud.set(0, 1, "t", 5000);
    cloud.set(0, 0, "time", 0.0);
    cloud.set(0, 1, "time", 0.25);
    const RawScan s = decode_point_cloud2(cloud.view, "test");
    REQUIRE(s.point_times.size() == 2);
    CHECK(s.point_times[1] == 0.25f);
  }
}

TEST_CASE("decode_point_cloud2 passes non-finite values on and reads empty clouds", "[point_cloud2]") {
  Cloud cloud(1, 2, 12, 24, {{"x", 0, dt(FT::kFloat32), 1}, {"y", 4, dt(FT::kFloat32), 1},
                             {"z", 8, dt(FT::kFloat32), 1}});
  cloud.set(0, 0, "x", std::numeric_limits<double>::quiet_NaN());
  cloud.set(0, 0, "y", 1);
  cloud.set(0, 0, "z", 2);
  cloud.set(0, 1, "x", std::numeric_limits<double>::infinity());
  cloud.set(0, 1, "y", 3);
  cloud.set(0, 1, "z", 4);
  const RawScan s = decode_point_cloud2(cloud.view, "test");
  REQUIRE(s.points.size() == 2);
  CHECK(std::isnan(s.points[0].x));
  CHECK(std::isinf(s.points[1].x));
  CHECK(s.points[1].z == 4.0f);

  Cloud empty(0, 0, 12, 0, cloud.view.fields);
  CHECK(decode_point_cloud2(empty.view, "test").points.empty());
  Cloud no_row(5, 0, 12, 0, cloud.view.fields);
  CHECK(decode_point_cloud2(no_row.view, "test").points.empty());
}

TEST_CASE("decode_point_cloud2 refuses bad layouts naming the message", "[point_cloud2]") {
  const std::vector<PointField2> xyz{
      {"x", 0, dt(FT::kFloat32), 1}, {"y", 4, dt(FT::kFloat32), 1}, {"z", 8, dt(FT::kFloat32), 1}};
  SECTION("no x") {
    Cloud c(1, 2, 12, 24, {{"y", 4, dt(FT::kFloat32), 1}, {"z", 8, dt(FT::kFloat32), 1}});
    const std::string e = decode_error(c.view);
    CHECK_THAT(e, Contains("drive.bag:/points message 3") && Contains("no 'x' field (fields: y z)"));
  }
  SECTION("no fields at all") {
    Cloud c(1, 2, 12, 24, {});
    CHECK_THAT(decode_error(c.view), Contains("no 'x' field (fields: none)"));
  }
  SECTION("a field beyond point_step") {
    auto f = xyz;
    f[2].offset = 10;
    Cloud c(1, 2, 12, 24, f);
    CHECK_THAT(decode_error(c.view), Contains("field 'z'") && Contains("beyond point_step 12"));
  }
  SECTION("an unknown datatype") {
    auto f = xyz;
    f[1].datatype = 9;
    Cloud c(1, 2, 12, 24, f);
    CHECK_THAT(decode_error(c.view), Contains("field 'y' has unknown datatype 9"));
  }
  SECTION("big-endian data") {
    Cloud c(1, 2, 12, 24, xyz);
    c.view.is_bigendian = true;
    CHECK_THAT(decode_error(c.view), Contains("big-endian"));
  }
  SECTION("data size not height x row_step") {
    Cloud c(2, 2, 12, 24, xyz);
    c.view.data_size -= 1;
    CHECK_THAT(decode_error(c.view), Contains("data holds 47 bytes, not height 2 x row_step 24"));
  }
  SECTION("row_step below width x point_step") {
    Cloud c(1, 2, 12, 20, xyz);
    CHECK_THAT(decode_error(c.view), Contains("row_step 20 is less than width 2 x point_step 12"));
  }
  SECTION("point_step 0") {
    Cloud c(1, 2, 0, 0, xyz);
    CHECK_THAT(decode_error(c.view), Contains("point_step is 0"));
  }
  SECTION("a field of count 0") {
    auto f = xyz;
    f[0].count = 0;
    Cloud c(1, 2, 12, 24, f);
    CHECK_THAT(decode_error(c.view), Contains("field 'x' has count 0"));
  }
  SECTION("a field name with control characters is echoed printable") {
    Cloud c(1, 2, 12, 24, {{"y\n", 4, dt(FT::kFloat32), 1}});
    const std::string e = decode_error(c.view);
    CHECK(e.find('\n') == std::string::npos);
  }
}

TEST_CASE("encode_point_cloud2 round trips through the decoder bit for bit", "[point_cloud2]") {
  std::mt19937 rng(11);
  std::normal_distribution<float> g(0.f, 30.f);
  PointCloud pc(257);
  std::vector<float> times(pc.size());
  for (std::size_t i = 0; i < pc.size(); ++i) {
    pc[i] = {g(rng), g(rng), g(rng), std::abs(g(rng))};
    times[i] = 0.1f * static_cast<float>(i) / static_cast<float>(pc.size());
  }
  pc[5].x = std::numeric_limits<float>::quiet_NaN();

  for (const bool with_times : {false, true}) {
    CAPTURE(with_times);
    const EncodedPointCloud2 e = encode_point_cloud2(pc, with_times ? times : std::vector<float>{});
    CHECK(e.point_step == (with_times ? 20u : 16u));
    REQUIRE(e.data.size() == pc.size() * e.point_step);
    PointCloud2View v;
    v.height = 1;
    v.width = static_cast<std::uint32_t>(pc.size());
    v.point_step = e.point_step;
    v.row_step = e.point_step * v.width;
    v.fields = e.fields;
    v.data = e.data.data();
    v.data_size = e.data.size();
    const RawScan s = decode_point_cloud2(v, "test");
    REQUIRE(s.points.size() == pc.size());
    CHECK(std::memcmp(s.points.data(), pc.data(), pc.size() * sizeof(PointXYZI)) == 0);
    CHECK_FALSE(s.no_intensity);
    if (with_times) {
      REQUIRE(s.point_times.size() == times.size());
      // times[0] == 0, so the offsets from the first point are the times themselves.
      CHECK(std::memcmp(s.point_times.data(), times.data(), times.size() * sizeof(float)) == 0);
    } else {
      CHECK(s.point_times.empty());
    }
  }
  CHECK_THROWS_AS(encode_point_cloud2(pc, std::vector<float>(3)), std::invalid_argument);
  CHECK(encode_point_cloud2({}).data.empty());
}
