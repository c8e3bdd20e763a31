// Map files holding a FAISS index (version 3's index part; compiled only when CMake found FAISS):
// a map whose index is approximate saves it (live segments only, renumbered) and loads it back with
// the same neighbours; loaded for an exact map its codes come back decoded; a truncated or corrupt
// index part is an InputError naming the file.
#include <algorithm>
#include <cstring>

#include <catch2/catch.hpp>

#include "../recognition/approximate_test_data.hpp"
#include "segmap/io/binary.hpp"
#include "segmap/common/error.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/localization/map_file.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::localization;
namespace fs = std::filesystem;

namespace {

recognition::SegmentMapConfig ivf_config() {
  recognition::SegmentMapConfig c;
  c.duplicate_distance_m = 0.5;
  c.index.type = "faiss-ivf";
  c.index.exact_below = 2000;
  c.index.nlist = 16;
  return c;
}

std::string error_of(const fs::path& p, const recognition::SegmentMapConfig& c) {
  try {
    load_map_file(p, c);
  } catch (const Error& e) {
    return e.what();
  }
  return "";
}

// Neighbours as (segment id, distance): slot numbers differ between a map and its saved copy.
std::vector<std::vector<std::pair<std::uint64_t, float>>> by_id(const recognition::SegmentMap& map,
                                                                const DescriptorMatrix& q, std::size_t k) {
  std::vector<std::vector<std::pair<std::uint64_t, float>>> out;
  for (const auto& r : map.knn(q, k)) {
    out.emplace_back();
    for (const auto& n : r) out.back().emplace_back(map.entry(n.index).id, n.distance);
  }
  return out;
}

}  // namespace

TEST_CASE("map file with a FAISS index: save and load give the same neighbours; a bad index part is an error",
          "[localization][map_file][faiss]") {
  REQUIRE(recognition::have_faiss());
  test::TempDir tmp("segmap-map-file-faiss");
  const int dim = 32;
  const DescriptorMatrix data = recognition::ann_test::clustered_descriptors(dim, 3600, 40, 51);
  const DescriptorMatrix queries = recognition::ann_test::queries_near(data, 60, 52);
  recognition::SegmentMap map(dim, ivf_config());
  // 3000 places; the last 600 inserts replace places 0-599 (more points): masked slots in the index.
  for (Eigen::Index i = 0; i < 3600; ++i) {
    recognition::MapSegment s;
    s.id = std::uint64_t(i);
    const Eigen::Index p = i % 3000;
    s.centroid = Eigen::Vector3d(2.0 * double(p % 60), 2.0 * double(p / 60), 0);
    s.num_points = std::uint32_t(100 + i / 3000);
    s.time = 0.1 * double(i);
    map.insert(s, data.col(i));
  }
  REQUIRE(map.size() == 3000);
  REQUIRE(map.index().approximate());
  REQUIRE(map.index().removed() == 600);
  description::DescriptorSignature sig;
  sig.kind = "test";
  sig.dim = dim;
  const fs::path path = tmp / "faiss.map";
  save_map_file(path, map, sig, {Pose::Identity()}, false, "test");

  const MapFile loaded = load_map_file(path, ivf_config());
  CHECK(loaded.faiss_index);
  CHECK_FALSE(loaded.int8_descriptors);
  REQUIRE(loaded.map.size() == 3000);
  REQUIRE(loaded.map.slots() == 3000);
  REQUIRE(loaded.map.index().approximate());
  CHECK(loaded.map.index().removed() == 0);
  // The same neighbours at the same distances (the same codes in the same lists).
  const auto a = by_id(map, queries, 24), b = by_id(loaded.map, queries, 24);
  REQUIRE(a.size() == b.size());
  for (std::size_t q = 0; q < a.size(); ++q) {
    REQUIRE(a[q].size() == b[q].size());
    for (std::size_t j = 0; j < a[q].size(); ++j) REQUIRE(a[q][j].second == b[q][j].second);
    auto sa = a[q], sb = b[q];
    std::sort(sa.begin(), sa.end());
    std::sort(sb.begin(), sb.end());
    CHECK(sa == sb);
  }
  std::uint32_t k = 0;
  for (std::uint32_t i = 0; i < map.slots(); ++i) {
    if (!map.alive(i)) continue;
    REQUIRE(loaded.map.entry(k).id == map.entry(i).id);
    REQUIRE(loaded.map.descriptor(k) == map.descriptor(i));
    ++k;
  }
  // A map loaded after it keeps growing through the loaded index.
  {
    MapFile more = load_map_file(path, ivf_config());
    recognition::MapSegment s;
    s.id = 999999;
    s.centroid = Eigen::Vector3d(-100, -100, 0);
    REQUIRE(more.map.insert(s, data.col(0)).inserted);
    CHECK(more.map.index().size() == 3001);
    CHECK(more.map.entry(more.map.knn(data.col(0), 1)[0][0].index).id == 999999);
  }
  // An exact map (the default config) gets the codes decoded into its storage.
  recognition::SegmentMapConfig exact;
  exact.descriptors.descriptor_storage = "float";
  const MapFile decoded = load_map_file(path, exact);
  CHECK_FALSE(decoded.map.index().approximate());
  for (std::uint32_t i = 0; i < 3000; i += 37) CHECK(decoded.map.descriptor(i) == loaded.map.descriptor(i));
  CHECK(load_map_file(path).map.descriptors().quantised());  // int8 (the default storage): re-quantised

  const std::string bytes = io::read_file(path);
  // The index part (u8 kind 1, u64 bytes, FAISS's bytes) ends where the checksum starts.
  std::uint64_t blob = 0;
  std::size_t part = std::string::npos;
  for (std::size_t at = bytes.size() - 8 - 9; at > 0; --at) {
    std::uint64_t n = 0;
    std::memcpy(&n, bytes.data() + at + 1, 8);
    if (bytes[at] == 1 && at + 9 + n == bytes.size() - 8) {
      part = at;
      blob = n;
      break;
    }
  }
  REQUIRE(part != std::string::npos);
  REQUIRE(blob >= 3000 * std::size_t(dim + 8 + 8));  // an SQ8 code, an id and a direct map entry a segment
  SECTION("truncated inside the index part") {
    for (std::size_t n : {part + 4, part + 9 + 100, part + 9 + std::size_t(blob) / 2, bytes.size() - 9}) {
      INFO("length " << n);
      io::write_file_atomic(tmp / "cut.map", bytes.substr(0, n));
      const std::string e = error_of(tmp / "cut.map", ivf_config());
      CHECK(e.find((tmp / "cut.map").string() + ": truncated map file") != std::string::npos);
      CHECK(e.find('\n') == std::string::npos);
    }
  }
  SECTION("a changed byte inside the FAISS index is caught by the checksum") {
    std::string s = bytes;
    s[part + 9 + std::size_t(blob) / 2] ^= 0x20;
    io::write_file_atomic(tmp / "flip.map", s);
    CHECK(error_of(tmp / "flip.map", ivf_config()).find("flip.map: corrupt map file: checksum mismatch") !=
          std::string::npos);
  }
  SECTION("a FAISS index FAISS rejects, or of another size, behind a valid checksum") {
    std::string s = bytes;
    s.replace(part + 9, 4, "XXXX");  // FAISS's index type tag
    const std::uint64_t sum = io::fnv1a64(s.data(), s.size() - 8);
    std::memcpy(&s[s.size() - 8], &sum, 8);
    io::write_file_atomic(tmp / "foreign.map", s);
    const std::string e = error_of(tmp / "foreign.map", ivf_config());
    CHECK(e.find("foreign.map: the FAISS index cannot be read") != std::string::npos);
    CHECK(e.find('\n') == std::string::npos);
    // The same bytes for the exact map: decoding needs FAISS's reading too.
    CHECK(error_of(tmp / "foreign.map", exact).find("foreign.map") != std::string::npos);
  }
}
