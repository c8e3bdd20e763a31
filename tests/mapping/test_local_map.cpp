// The voxel hash index against std::map, and the local map's voxel bookkeeping.

#include <map>
#include <random>
#include <tuple>

#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/mapping/local_map.hpp"

using namespace segmap;
using namespace segmap::mapping;

TEST_CASE("voxel hash index agrees with std::map under random inserts and erases", "[mapping]") {
  std::mt19937 rng(42);
  std::uniform_int_distribution<int> coord(-40, 40);  // dense: long probe runs, many shifts
  VoxelHashIndex index;
  std::map<std::tuple<int, int, int>, std::uint32_t> oracle;
  for (int step = 0; step < 200000; ++step) {
    const int x = coord(rng), y = coord(rng), z = coord(rng) / 8;
    const auto key = std::make_tuple(x, y, z);
    if (rng() % 3 == 0) {
      index.erase(x, y, z);
      oracle.erase(key);
    } else {
      bool inserted = false;
      const std::uint32_t v = index.find_or_insert(x, y, z, static_cast<std::uint32_t>(step), inserted);
      auto [it, fresh] = oracle.emplace(key, static_cast<std::uint32_t>(step));
      REQUIRE(inserted == fresh);
      REQUIRE(v == it->second);
    }
    if (step % 20000 == 0) {
      for (const auto& [k, v] : oracle) REQUIRE(index.find(std::get<0>(k), std::get<1>(k), std::get<2>(k)) == v);
    }
  }
  REQUIRE(index.size() == oracle.size());
  std::size_t found = 0;
  for (int x = -40; x <= 40; ++x)
    for (int y = -40; y <= 40; ++y)
      for (int z = -5; z <= 5; ++z) {
        const auto it = oracle.find(std::make_tuple(x, y, z));
        const std::uint32_t v = index.find(x, y, z);
        if (it == oracle.end()) {
          REQUIRE(v == VoxelHashIndex::kMissing);
        } else {
          REQUIRE(v == it->second);
          ++found;
        }
      }
  CHECK(found == oracle.size());
}

TEST_CASE("local map: activation count, running mean, slot recycling", "[mapping]") {
  LocalMapConfig cfg;
  cfg.min_points_per_voxel = 2;
  LocalMap map(cfg);
  std::vector<VoxelId> fresh;
  map.insert({{0.01f, 0.01f, 0.01f}, {0.55f, 0.05f, 0.05f}}, nullptr, 0, fresh);
  CHECK(fresh.empty());
  CHECK(map.num_voxels() == 2);
  CHECK(map.num_active() == 0);
  map.insert({{0.03f, 0.05f, 0.07f}}, nullptr, 1, fresh);
  REQUIRE(fresh.size() == 1);
  const Voxel& v = map.voxel(fresh[0]);
  CHECK(v.active);
  CHECK(v.activation_frame == 1);
  CHECK(v.mean.x() == Approx(0.02f));
  CHECK(v.mean.z() == Approx(0.04f));
  CHECK(map.find(map.key_of({0.0f, 0.0f, 0.0f})) == fresh[0]);
  const std::size_t cap = map.capacity();
  map.remove(fresh[0]);
  CHECK(map.num_active() == 0);
  CHECK(map.find(map.key_of({0.0f, 0.0f, 0.0f})) == kNoVoxel);
  fresh.clear();
  map.insert({{-3.f, 2.f, 1.f}}, nullptr, 2, fresh);
  CHECK(map.capacity() == cap);  // the freed slot was reused
  CHECK_THROWS_AS(map.key_of({2e6f, 0.f, 0.f}), InputError);
  CHECK_THROWS_AS(LocalMap(LocalMapConfig{0.0, 1, 50.0}), ConfigError);
}
