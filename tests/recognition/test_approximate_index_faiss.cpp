// ApproximateIndex with FAISS (compiled only when CMake found FAISS): recall@k of the IVF-SQ8 index
// against the exact float oracle on clustered random data above a stated floor, masking, incremental
// insertion after training, save/load giving the same neighbours, a corrupt FAISS blob an InputError.
// Floors: recall@10 and @64 >= 0.95 (nlist 64, nprobe 8).
// SegmentMap with map.index.type faiss-ivf: identical to the exact map below the
// threshold, recall against the exact map above it, descriptors decoded from the SQ8 codes, and
// replacement + compaction keeping slot numbers, masks and distances consistent with an exact oracle.
#include <algorithm>
#include <cmath>
#include <set>

#include <catch2/catch.hpp>

#include "approximate_test_data.hpp"
#include "segmap/common/error.hpp"
#include "segmap/recognition/approximate_index.hpp"
#include "segmap/recognition/segment_map.hpp"
#include "test_support.hpp"

using namespace segmap;
using namespace segmap::recognition;
using segmap::recognition::ann_test::clustered_descriptors;
using segmap::recognition::ann_test::queries_near;

namespace {

DescriptorIndexConfig float_storage() {
  DescriptorIndexConfig e;
  e.descriptor_storage = "float";
  return e;
}

// Mean fraction of the oracle's k nearest (among allowed) that `got` found.
double recall(const std::vector<std::vector<Neighbor>>& got, const std::vector<std::vector<Neighbor>>& oracle) {
  double sum = 0;
  for (std::size_t q = 0; q < oracle.size(); ++q) {
    std::set<std::uint32_t> truth;
    for (const auto& n : oracle[q]) truth.insert(n.index);
    std::size_t hit = 0;
    for (const auto& n : got[q]) hit += truth.count(n.index);
    sum += double(hit) / double(truth.size());
  }
  return sum / double(oracle.size());
}

ApproximateIndexConfig ivf() {
  ApproximateIndexConfig c;
  c.type = "faiss-ivf";
  c.exact_below = 4000;
  c.nlist = 64;
  c.nprobe = 8;
  return c;
}

}  // namespace

TEST_CASE("FAISS IVF recall@k against the exact oracle", "[approximate_index][faiss]") {
  REQUIRE(have_faiss());
  const DescriptorMatrix map = clustered_descriptors(64, 20000, 200, 11);
  const DescriptorMatrix queries = queries_near(map, 200, 12);
  ApproximateIndex idx(64, ivf(), float_storage());
  // Incremental: one by one up to and past the threshold, then a block.
  for (Eigen::Index i = 0; i < 6000; ++i) idx.add(map.col(i));
  REQUIRE(idx.approximate());
  idx.add_all(DescriptorMatrix(map.rightCols(14000)));
  REQUIRE(idx.size() == 20000);
  const DescriptorIndex oracle(map, float_storage());
  const double r10 = recall(idx.knn(queries, 10), oracle.knn(queries, 10));
  const double r64 = recall(idx.knn(queries, 64), oracle.knn(queries, 64));
  INFO("recall@10 " << r10 << ", recall@64 " << r64);
  CHECK(r10 >= 0.95);
  CHECK(r64 >= 0.95);
  // Memory: SQ8 codes + ids, well under the float storage of 260 bytes an entry.
  CHECK(idx.memory_bytes() < std::size_t(20000) * 90);

  // Masks: allowed and removed entries are never returned, and recall holds among the allowed ones.
  std::vector<std::uint8_t> allowed(20000, 1);
  for (std::size_t i = 0; i < allowed.size(); i += 2) allowed[i] = 0;
  for (std::uint32_t i = 1; i < 20000; i += 10) idx.remove(i);
  std::vector<std::uint8_t> live = allowed;
  for (std::size_t i = 1; i < live.size(); i += 10) live[i] = 0;
  const auto got = idx.knn(queries, 10, allowed);
  for (const auto& r : got)
    for (const auto& n : r) REQUIRE(live[n.index]);
  CHECK(recall(got, oracle.knn(queries, 10, live)) >= 0.9);
}

TEST_CASE("FAISS IVF blob round trip gives the same neighbours; a corrupt blob is an error", "[approximate_index][faiss]") {
  const DescriptorMatrix map = clustered_descriptors(32, 8000, 50, 21);
  const DescriptorMatrix queries = queries_near(map, 40, 22);
  ApproximateIndex idx(32, ivf(), float_storage());
  idx.add_all(map);
  REQUIRE(idx.approximate());
  const std::vector<std::uint8_t> blob = idx.faiss_blob();
  const std::string path = "ivf.map";
  const ApproximateIndex back = ApproximateIndex::from_faiss_blob(blob, 32, 8000, ivf(), float_storage(), path);
  REQUIRE(back.approximate());
  REQUIRE(back.removed() == 0);
  const auto a = idx.knn(queries, 16), b = back.knn(queries, 16);
  REQUIRE(a.size() == b.size());
  for (std::size_t q = 0; q < a.size(); ++q) {
    REQUIRE(a[q].size() == b[q].size());
    for (std::size_t j = 0; j < a[q].size(); ++j) REQUIRE(a[q][j].index == b[q][j].index);
  }
  // Same seed, same data: the same lists and neighbours.
  ApproximateIndex again(32, ivf(), float_storage());
  again.add_all(map);
  const auto c = again.knn(queries, 16);
  for (std::size_t q = 0; q < a.size(); ++q) {
    REQUIRE(a[q].size() == c[q].size());
    for (std::size_t j = 0; j < a[q].size(); ++j) REQUIRE(a[q][j].index == c[q][j].index);
  }
  // Added after load: continues with the next id.
  ApproximateIndex more = ApproximateIndex::from_faiss_blob(blob, 32, 8000, ivf(), float_storage(), path);
  REQUIRE(more.add(map.col(0)) == 8000);
  // Another entry count than the blob's.
  REQUIRE_THROWS_WITH(ApproximateIndex::from_faiss_blob(blob, 32, 7999, ivf(), float_storage(), path),
                      Catch::Contains(path) && Catch::Contains("7999"));

  const std::vector<std::uint8_t> cut(blob.begin(), blob.begin() + std::ptrdiff_t(blob.size() * 3 / 4));
  REQUIRE_THROWS_WITH(ApproximateIndex::from_faiss_blob(cut, 32, 8000, ivf(), float_storage(), path),
                      Catch::Contains(path));
  // A blob FAISS does not recognise (another index type or version): FAISS's own error, as an
  // InputError naming the file.
  std::vector<std::uint8_t> other = blob;
  REQUIRE(other.size() > 4);
  for (int i = 0; i < 4; ++i) other[std::size_t(i)] = 'X';
  REQUIRE_THROWS_AS(ApproximateIndex::from_faiss_blob(other, 32, 8000, ivf(), float_storage(), path), InputError);
  REQUIRE_THROWS_WITH(ApproximateIndex::from_faiss_blob(other, 32, 8000, ivf(), float_storage(), path),
                      Catch::Contains(path) && Catch::Contains("FAISS"));
}

namespace {

SegmentMapConfig map_config(const std::string& type) {
  SegmentMapConfig c;
  c.duplicate_distance_m = 0;  // every insert is kept
  c.index.type = type;
  c.index.exact_below = 2000;
  c.index.nlist = 16;
  return c;
}

MapSegment segment_at(std::uint64_t id, double x, double y, std::uint32_t points) {
  MapSegment s;
  s.id = id;
  s.centroid = Eigen::Vector3d(x, y, 0);
  s.num_points = points;
  s.time = double(id);
  return s;
}

// The k nearest live (and allowed) slots by brute force over the map's own (decoded) descriptors:
// the oracle of what the index should return, slot numbers included.
std::vector<std::vector<Neighbor>> brute_force(const SegmentMap& map, const DescriptorMatrix& queries, std::size_t k,
                                               const std::vector<std::uint8_t>& allowed = {}) {
  std::vector<std::uint32_t> slots;
  for (std::uint32_t i = 0; i < map.slots(); ++i)
    if (map.alive(i) && (allowed.empty() || allowed[i])) slots.push_back(i);
  DescriptorMatrix m(queries.rows(), Eigen::Index(slots.size()));
  for (std::size_t j = 0; j < slots.size(); ++j) m.col(Eigen::Index(j)) = map.descriptor(slots[j]);
  DescriptorIndexConfig f;
  f.descriptor_storage = "float";
  auto r = DescriptorIndex(m, f).knn(queries, k);
  for (auto& q : r)
    for (auto& n : q) n.index = slots[n.index];
  return r;
}

// Every returned slot is live and allowed, and its distance is the one to the slot's descriptor.
void require_consistent(const SegmentMap& map, const DescriptorMatrix& queries,
                        const std::vector<std::vector<Neighbor>>& got, const std::vector<std::uint8_t>& allowed = {}) {
  for (std::size_t q = 0; q < got.size(); ++q)
    for (const Neighbor& n : got[q]) {
      REQUIRE(n.index < map.slots());
      REQUIRE(map.alive(n.index));
      if (!allowed.empty()) REQUIRE(allowed[n.index]);
      const float d = (map.descriptor(n.index) - queries.col(Eigen::Index(q))).norm();
      REQUIRE(std::abs(n.distance - d) <= 1e-3f * (1.f + d));
    }
}

}  // namespace

TEST_CASE("segment map with faiss-ivf: exact below exact_below, FAISS above, recall against the exact map",
          "[segment_map][approximate_index][faiss]") {
  const DescriptorMatrix data = clustered_descriptors(64, 6000, 60, 31);
  const DescriptorMatrix queries = queries_near(data, 200, 32);
  SegmentMap exact(64, map_config("exact")), ivf(64, map_config("faiss-ivf"));
  REQUIRE(SegmentMapConfig{}.index.type == "exact");  // the default changes nothing
  for (Eigen::Index i = 0; i < 1999; ++i) {
    exact.insert(segment_at(std::uint64_t(i), double(i), 0, 100), data.col(i));
    ivf.insert(segment_at(std::uint64_t(i), double(i), 0, 100), data.col(i));
  }
  // Below the threshold: the same exact index, the same neighbours and distances, masks included.
  REQUIRE_FALSE(ivf.index().approximate());
  std::vector<std::uint8_t> allowed(1999, 1);
  for (std::size_t i = 0; i < allowed.size(); i += 3) allowed[i] = 0;
  for (const bool masked : {false, true}) {
    const std::vector<std::uint8_t> flags = masked ? allowed : std::vector<std::uint8_t>{};
    ann_test::require_same(exact.knn(queries, 20, flags), ivf.knn(queries, 20, flags));
  }
  // The 2000th live entry trains the index; the rest go into its lists.
  for (Eigen::Index i = 1999; i < data.cols(); ++i) {
    exact.insert(segment_at(std::uint64_t(i), double(i), 0, 100), data.col(i));
    ivf.insert(segment_at(std::uint64_t(i), double(i), 0, 100), data.col(i));
    if (i == 1999) REQUIRE(ivf.index().approximate());
  }
  REQUIRE(ivf.size() == 6000);
  CHECK(ivf.descriptors().size() == 0);  // no second copy: FAISS is the only store
  DescriptorIndexConfig f;
  f.descriptor_storage = "float";
  const DescriptorIndex oracle(data, f);
  const auto got10 = ivf.knn(queries, 10), got64 = ivf.knn(queries, 64);
  const double r10 = recall(got10, oracle.knn(queries, 10)), r64 = recall(got64, oracle.knn(queries, 64));
  const double exact64 = recall(exact.knn(queries, 64), oracle.knn(queries, 64));
  INFO("recall@10 " << r10 << ", recall@64 " << r64 << " (exact int8 map: " << exact64 << ")");
  CHECK(r10 >= 0.95);
  CHECK(r64 >= 0.95);
  require_consistent(ivf, queries, got64);
  // Against the map's own decoded descriptors (what FAISS searches) only the probing misses.
  CHECK(recall(got64, brute_force(ivf, queries, 64)) >= 0.97);
  // `allowed` is honoured inside the search: recall holds among the allowed entries.
  std::vector<std::uint8_t> half(6000, 1);
  for (std::size_t i = 0; i < half.size(); i += 2) half[i] = 0;
  const auto masked = ivf.knn(queries, 10, half);
  require_consistent(ivf, queries, masked, half);
  CHECK(recall(masked, brute_force(ivf, queries, 10, half)) >= 0.95);
  // Decoded SQ8 codes (after the exact int8 store's codes for the first 2000) stay close to the input,
  // against 2.4, a query's distance to the entry it was drawn from. The tail is clamping: by the int8
  // store between its refits (the first 2000) and by SQ8 outside the ranges of the 2000 training entries.
  auto errors = [&](std::uint32_t from, std::uint32_t to) {
    std::vector<double> e;
    for (std::uint32_t i = from; i < to; ++i) e.push_back((ivf.descriptor(i) - data.col(i)).norm());
    std::sort(e.begin(), e.end());
    return e;
  };
  const std::vector<double> early = errors(0, 2000), late = errors(2000, 6000), all = errors(0, 6000);
  double sum = 0;
  for (double e : all) sum += e;
  INFO("decode error: mean " << sum / 6000 << ", median " << all[3000] << ", p99 " << all[5940] << " (first 2000: "
                             << early[1980] << ", later: " << late[3960] << "), worst " << all.back());
  CHECK(sum / 6000 < 0.1);
  CHECK(all[3000] < 0.1);
  CHECK(all[5940] < 0.5);
  CHECK(all.back() < 1.5);
  // Memory: SQ8 code + FAISS id + direct map + flags, under the target of 100 bytes a segment.
  const double per = double(ivf.index().memory_bytes()) / 6000.0;
  INFO("index bytes a segment " << per);
  CHECK(per < 90);
  CHECK(ivf.size_report().index_bytes == ivf.index().memory_bytes());
}

TEST_CASE("segment map with faiss-ivf: replacement and compaction keep results consistent with an exact oracle",
          "[segment_map][approximate_index][faiss]") {
  // 2500 places on a grid, observed 4 times: each pass replaces every segment of the last (more
  // points), so replaced entries are masked and the map compacts when they outnumber the live ones.
  const int places = 2500, passes = 4;
  const DescriptorMatrix data = clustered_descriptors(64, places * passes, 50, 41);
  const DescriptorMatrix queries = queries_near(data.rightCols(places), 100, 42);
  SegmentMapConfig ci = map_config("faiss-ivf"), ce = map_config("exact");
  ci.duplicate_distance_m = ce.duplicate_distance_m = 0.5;
  SegmentMap ivf(64, ci), exact(64, ce);
  std::size_t compactions = 0;
  for (int pass = 0; pass < passes; ++pass) {
    for (int p = 0; p < places; ++p) {
      const Eigen::Index col = Eigen::Index(pass * places + p);
      const MapSegment s = segment_at(std::uint64_t(col), 2.0 * (p % 50), 2.0 * (p / 50), std::uint32_t(100 + pass));
      const std::size_t before = ivf.slots();
      const auto ri = ivf.insert(s, data.col(col));
      const auto re = exact.insert(s, data.col(col));
      REQUIRE(ri.replaced == re.replaced);
      if (ivf.slots() < before) ++compactions;
    }
    INFO("pass " << pass << ": " << ivf.size() << " live of " << ivf.slots() << " slots");
    REQUIRE(ivf.size() == std::size_t(places));
    REQUIRE(ivf.index().removed() == ivf.slots() - ivf.size());  // the index masks what the map replaced
    if (pass == 0) REQUIRE(ivf.index().approximate());
    // The same live segments as the exact map (the duplicate rule ignores descriptors) ...
    std::set<std::uint64_t> li, le;
    for (std::uint32_t i = 0; i < ivf.slots(); ++i)
      if (ivf.alive(i)) li.insert(ivf.entry(i).id);
    for (std::uint32_t i = 0; i < exact.slots(); ++i)
      if (exact.alive(i)) le.insert(exact.entry(i).id);
    REQUIRE(li == le);
    // ... and neighbours that are live slots at their descriptors' distances, as the oracle's.
    const auto got = ivf.knn(queries, 32);
    require_consistent(ivf, queries, got);
    CHECK(recall(got, brute_force(ivf, queries, 32)) >= 0.95);
  }
  CHECK(compactions >= 1);
  // An explicit compaction renumbers the slots and changes nothing else: same segments, same distances.
  const auto before = ivf.knn(queries, 32);
  std::vector<std::vector<std::uint64_t>> ids_before(before.size());
  for (std::size_t q = 0; q < before.size(); ++q)
    for (const auto& n : before[q]) ids_before[q].push_back(ivf.entry(n.index).id);
  const std::size_t slots_before = ivf.slots();
  ivf.compact();
  REQUIRE(ivf.slots() == ivf.size());
  REQUIRE(ivf.slots() < slots_before);
  REQUIRE(ivf.index().approximate());
  REQUIRE(ivf.index().removed() == 0);
  const auto after = ivf.knn(queries, 32);
  require_consistent(ivf, queries, after);
  for (std::size_t q = 0; q < after.size(); ++q) {
    REQUIRE(after[q].size() == before[q].size());
    std::vector<std::uint64_t> ids_after;
    for (std::size_t j = 0; j < after[q].size(); ++j) {
      REQUIRE(after[q][j].distance == before[q][j].distance);
      ids_after.push_back(ivf.entry(after[q][j].index).id);
    }
    std::sort(ids_after.begin(), ids_after.end());
    std::sort(ids_before[q].begin(), ids_before[q].end());
    CHECK(ids_after == ids_before[q]);
  }
  // Copies of the index are deep (the FAISS index is cloned): unchanged when the original grows.
  const ApproximateIndex copy = ivf.index();
  for (int i = 0; i < 50; ++i) ivf.insert(segment_at(std::uint64_t(900000 + i), 500.0 + i, 500, 1000), queries.col(i));
  REQUIRE(copy.size() + 50 == ivf.index().size());
  const auto c = copy.knn(queries, 32);
  for (std::size_t q = 0; q < c.size(); ++q) {
    REQUIRE(c[q].size() == after[q].size());
    for (std::size_t j = 0; j < c[q].size(); ++j) REQUIRE(c[q][j].index == after[q][j].index);
  }
}

TEST_CASE("FAISS IVF-PQ: recall against the exact oracle with 32-byte codes; the blob round trip and subset keep the neighbours",
          "[approximate_index][faiss]") {
  REQUIRE(have_faiss());
  const DescriptorMatrix map = clustered_descriptors(64, 20000, 200, 31);
  const DescriptorMatrix queries = queries_near(map, 200, 32);
  ApproximateIndexConfig c = ivf();
  c.codes = "pq";
  c.pq_bytes = 32;
  ApproximateIndex idx(64, c, float_storage());
  idx.add_all(map);
  REQUIRE(idx.approximate());
  CHECK(idx.bytes_per_descriptor() == 32);
  const DescriptorIndex oracle(map, float_storage());
  const double r64 = recall(idx.knn(queries, 64), oracle.knn(queries, 64));
  INFO("recall@64 " << r64);
  CHECK(r64 >= 0.9);  // below SQ8's floor: PQ codes are coarser
  // 32 code bytes + 8 id + 8 direct map an entry, and the centres: under SQ8's 80.
  CHECK(idx.memory_bytes() < std::size_t(20000) * 56);
  // Decoded codes stay near the input (PQ on the residual of 2-value sub-vectors).
  double err = 0, norm = 0;
  for (std::uint32_t i = 0; i < 200; ++i) {
    err += (idx.descriptor(i) - map.col(i)).squaredNorm();
    norm += map.col(i).squaredNorm();
  }
  CHECK(std::sqrt(err / norm) < 0.1);

  const ApproximateIndex back =
      ApproximateIndex::from_faiss_blob(idx.faiss_blob(), 64, 20000, c, float_storage(), "pq.map");
  CHECK(back.memory_bytes() < std::size_t(20000) * 56);  // FAISS's reader builds the tables: dropped again
  const auto a = idx.knn(queries, 16), b = back.knn(queries, 16);
  for (std::size_t q = 0; q < a.size(); ++q) {
    REQUIRE(a[q].size() == b[q].size());
    for (std::size_t j = 0; j < a[q].size(); ++j) REQUIRE(a[q][j].index == b[q][j].index);
  }
  // A subset copies the kept codes: its neighbours are the full index's among the kept entries.
  std::vector<std::uint32_t> keep;
  std::vector<std::uint8_t> kept(20000, 0);
  for (std::uint32_t i = 0; i < 20000; i += 3) {
    keep.push_back(i);
    kept[i] = 1;
  }
  const ApproximateIndex sub = idx.subset(keep);
  REQUIRE(sub.size() == keep.size());
  const auto s = sub.knn(queries, 10), full = idx.knn(queries, 10, kept);
  for (std::size_t q = 0; q < s.size(); ++q) {
    REQUIRE(s[q].size() == full[q].size());
    for (std::size_t j = 0; j < s[q].size(); ++j) {
      CHECK(keep[s[q][j].index] == full[q][j].index);
      // The same codes; FAISS sums the PQ tables in another order with a selector (a few ulps).
      CHECK(s[q][j].distance == Approx(full[q][j].distance).epsilon(1e-5));
    }
  }
  // pq_bytes must divide the descriptor's values: an error at construction, not at training.
  c.pq_bytes = 12;
  CHECK_THROWS_AS(ApproximateIndex(64, c), ConfigError);
  // PQ's 256 centres a sub-quantiser need 256 training entries: refused up front.
  c.pq_bytes = 32;
  c.exact_below = 200;
  CHECK_THROWS_WITH(ApproximateIndex(64, c), Catch::Contains("at least 256 training entries"));
}
