// int8 descriptors: the quantiser against its stated bound, the int8 index's distances
// against the float distances (the float index is the oracle) within the quantisation bound, kNN
// overlap with the float oracle, clamping and refits counted, compaction keeping the codes.
#include <algorithm>
#include <random>
#include <map>
#include <set>

#include <catch2/catch.hpp>

#include "segmap/common/error.hpp"
#include "segmap/recognition/descriptor_index.hpp"
#include "segmap/recognition/int8_dots.hpp"
#include "segmap/recognition/segment_map.hpp"

using namespace segmap;
using namespace segmap::recognition;

namespace {

DescriptorMatrix gaussian(int dim, int n, std::mt19937& rng, float sigma = 1.f) {
  std::normal_distribution<float> g(0.f, sigma);
  DescriptorMatrix m(dim, n);
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < dim; ++d) m(d, i) = g(rng);
  return m;
}

// Clustered descriptors, closer to a learned descriptor than white noise: `clusters` centres,
// members at 0.3 of the spread around them, dimensions of different scales and offsets.
DescriptorMatrix clustered(int dim, int n, int clusters, std::mt19937& rng) {
  const DescriptorMatrix centres = gaussian(dim, clusters, rng);
  std::normal_distribution<float> g(0.f, 0.3f);
  DescriptorMatrix m(dim, n);
  for (int i = 0; i < n; ++i)
    for (int d = 0; d < dim; ++d) m(d, i) = (1.f + 0.05f * float(d)) * (centres(d, i % clusters) + g(rng)) + 0.1f * float(d % 5);
  return m;
}

DescriptorIndexConfig float_storage() {
  DescriptorIndexConfig c;
  c.descriptor_storage = "float";
  return c;
}

DescriptorIndexConfig int8_config(int fit_size = 1, const std::string& distances = "integer") {
  DescriptorIndexConfig c;
  c.descriptor_storage = "int8";
  c.int8_fit_size = fit_size;
  c.int8_distances = distances;
  return c;
}

// Distances of a query to every entry, by entry.
std::vector<float> all_distances(const DescriptorIndex& index, const Eigen::VectorXf& q) {
  const auto r = index.knn(q, index.size());
  std::vector<float> d(index.size(), -1.f);
  for (const Neighbor& nb : r[0]) d[nb.index] = nb.distance;
  return d;
}

}  // namespace

TEST_CASE("quantiser: min/max fit, every fitted value within half a step, clamps counted", "[recognition][int8]") {
  std::mt19937 rng(3);
  const DescriptorMatrix m = gaussian(16, 500, rng, 2.f);
  const DescriptorQuantiser q = DescriptorQuantiser::fit(m);
  REQUIRE(q.dim() == 16);
  CHECK(q.problem().empty());
  for (int d = 0; d < 16; ++d) {
    CHECK(q.lo()[d] == Approx(m.row(d).minCoeff()).margin(1e-5));
    CHECK(q.hi()[d] == Approx(m.row(d).maxCoeff()).margin(1e-5));
    CHECK(q.scale[d] == Approx((m.row(d).maxCoeff() - m.row(d).minCoeff()) / 255.f));
  }
  std::vector<std::int8_t> c(16);
  std::size_t clamped = 0;
  std::set<int> codes_seen;
  for (int i = 0; i < m.cols(); ++i) {
    clamped += q.encode(m.col(i), c.data());
    const Eigen::VectorXf back = q.decode(c.data());
    for (int d = 0; d < 16; ++d) {
      // The bound, with float rounding of the decode (values up to ~8).
      CHECK(std::abs(back[d] - m(d, i)) <= 0.5f * q.scale[d] * 1.0001f + 2e-6f);
      codes_seen.insert(c[static_cast<std::size_t>(d)]);
    }
    CHECK((back - m.col(i)).norm() <= q.error_bound() * 1.0001f + 1e-5f);
  }
  CHECK(clamped == 0);
  CHECK(codes_seen.count(-128) == 1);  // the minimum of a dimension
  CHECK(codes_seen.count(127) == 1);   // and its maximum

  // Outside the range: clamped to the ends and counted; within half a step beyond it: not counted.
  Eigen::VectorXf x = m.col(0);
  x[0] = q.hi()[0] + 10.f;
  x[1] = q.lo()[1] - 10.f;
  x[2] = q.hi()[2] + 0.4f * q.scale[2];
  CHECK(q.encode(x, c.data()) == 2);
  CHECK(c[0] == 127);
  CHECK(c[1] == -128);
  CHECK(c[2] == 127);

  SECTION("a constant dimension decodes exactly; another value there is clamped") {
    DescriptorMatrix k = m;
    k.row(5).setConstant(1.25f);
    const DescriptorQuantiser qk = DescriptorQuantiser::fit(k);
    CHECK(qk.scale[5] == 0.f);
    CHECK(qk.encode(k.col(3), c.data()) == 0);
    CHECK(qk.decode(c.data())[5] == 1.25f);
    Eigen::VectorXf y = k.col(3);
    y[5] = 2.f;
    CHECK(qk.encode(y, c.data()) == 1);
  }
  SECTION("non-finite input is an error, never a code") {
    DescriptorMatrix bad = m;
    bad(3, 17) = std::numeric_limits<float>::quiet_NaN();
    CHECK_THROWS_WITH(DescriptorQuantiser::fit(bad), Catch::Contains("descriptor 17 has a non-finite value"));
    Eigen::VectorXf y = m.col(0);
    y[4] = std::numeric_limits<float>::infinity();
    CHECK_THROWS_AS(q.encode(y, c.data()), InputError);
    CHECK_THROWS_AS(DescriptorQuantiser::fit(DescriptorMatrix(16, 0)), InputError);
  }
  SECTION("an unusable stored quantiser is named") {
    DescriptorQuantiser b = q;
    b.scale[2] = -1.f;
    CHECK(b.problem() == "dimension 2 has a negative scale");
    b = q;
    b.zero[7] = std::numeric_limits<float>::quiet_NaN();
    CHECK(b.problem() == "dimension 7 has a non-finite scale or zero point");
  }
}

TEST_CASE("int8 kernel: every instruction set gives the oracle's integer sums", "[recognition][int8]") {
  std::mt19937 rng(11);
  std::uniform_int_distribution<int> code(-128, 127), weight(-32767, 32767);
  const int pairs = 33;  // an odd dimension pair count
  const std::size_t blocks = 7;
  const int nq = 7;  // 4 + 3: both query loops of the AVX2 kernel
  std::vector<std::int8_t> codes(blocks * int8::kLanes * 2 * pairs);
  for (auto& c : codes) c = static_cast<std::int8_t>(code(rng));
  std::vector<std::int32_t> w(std::size_t(nq) * pairs);
  std::vector<std::int16_t> w16(w.size() * 2);
  for (std::size_t i = 0; i < w.size(); ++i) {
    w16[2 * i] = static_cast<std::int16_t>(weight(rng));
    w16[2 * i + 1] = static_cast<std::int16_t>(weight(rng));
    w[i] = static_cast<std::int32_t>(static_cast<std::uint16_t>(w16[2 * i]) |
                                     (static_cast<std::uint32_t>(static_cast<std::uint16_t>(w16[2 * i + 1])) << 16));
  }
  const std::size_t rows = blocks * int8::kLanes;
  std::vector<std::int32_t> plain(rows * nq);
  int8::pair_dots(codes.data(), pairs, blocks, w.data(), nq, plain.data(), int8::Kernel::kPlain);
  for (const int8::Kernel k : {int8::Kernel::kAvx2, int8::Kernel::kAvx512Vnni}) {
    INFO(int8::kernel_name(k) << "; this CPU's best: " << int8::kernel_name(int8::best_kernel()));
    std::vector<std::int32_t> simd(rows * nq);
    int8::pair_dots(codes.data(), pairs, blocks, w.data(), nq, simd.data(), k);
    CHECK(simd == plain);
  }
  // The oracle: the sum written out.
  for (int j = 0; j < nq; ++j)
    for (std::size_t i = 0; i < rows; ++i) {
      long long sum = 0;
      const std::size_t b = i / int8::kLanes, e = i % int8::kLanes;
      for (int p = 0; p < pairs; ++p)
        for (int h = 0; h < 2; ++h)
          sum += (long long)w16[(std::size_t(j) * pairs + std::size_t(p)) * 2 + std::size_t(h)] *
                 codes[b * int8::kLanes * 2 * pairs + std::size_t(p) * 16 + e * 2 + std::size_t(h)];
      REQUIRE(plain[std::size_t(j) * rows + i] == sum);
    }
}

TEST_CASE("int8 index: distances within the quantisation bound of the float distances", "[recognition][int8]") {
  std::mt19937 rng(5);
  for (int dim : {64, 7}) {
    const int n = 700;  // not a multiple of 8: a partial last block
    const DescriptorMatrix map = gaussian(dim, n, rng);
    const DescriptorMatrix queries = gaussian(dim, 20, rng, 1.2f);
    const DescriptorIndex exact(map, float_storage());
    for (const std::string kernel : {"integer", "dequantised-gemm"}) {
      INFO("dim " << dim << ", " << kernel);
      const DescriptorIndex q8(map, int8_config(1, kernel));
      REQUIRE(q8.quantised());
      CHECK(q8.bytes_per_descriptor() == std::size_t(dim));
      CHECK(q8.values_clamped() == 0);
      const DescriptorQuantiser& qz = q8.quantiser();
      const float bound = qz.error_bound();  // ||m - m^||, hence |d(q, m) - d(q, m^)|
      for (int j = 0; j < queries.cols(); ++j) {
        const std::vector<float> d8 = all_distances(q8, queries.col(j));
        const std::vector<float> df = all_distances(exact, queries.col(j));
        // The integer kernel's query rounding: |q.m^ error| <= t/2 * sum|code| <= t/2 * 128 dim,
        // t = max_d |q_d scale_d| / 32767; in squared distance twice that.
        const float t = queries.col(j).cwiseProduct(qz.scale).cwiseAbs().maxCoeff() / 32767.f;
        const float d2_slack = kernel == "integer" ? t * 128.f * float(dim) : 0.f;
        for (int i = 0; i < n; ++i) {
          const float deq = (q8.descriptor(static_cast<std::uint32_t>(i)) - queries.col(j)).norm();  // slow oracle
          REQUIRE(d8[std::size_t(i)] >= 0.f);
          CHECK(std::abs(deq - df[std::size_t(i)]) <= bound + 1e-4f);
          CHECK(std::abs(d8[std::size_t(i)] * d8[std::size_t(i)] - deq * deq) <= d2_slack + 2e-4f * deq * deq + 1e-4f);
          CHECK(std::abs(d8[std::size_t(i)] - df[std::size_t(i)]) <= bound + std::sqrt(d2_slack) + 1e-3f);
        }
      }
    }
  }
}

TEST_CASE("int8 index: k = 64 neighbours overlap the float oracle's", "[recognition][int8]") {
  std::mt19937 rng(9);
  const int dim = 64, n = 5000, nq = 200, k = 64;
  const DescriptorMatrix map = clustered(dim, n, 250, rng);
  DescriptorMatrix queries(dim, nq);
  std::normal_distribution<float> g(0.f, 0.1f);
  for (int j = 0; j < nq; ++j)
    for (int d = 0; d < dim; ++d) queries(d, j) = map(d, (j * 37) % n) + g(rng);
  const auto want = DescriptorIndex(map, float_storage()).knn(queries, k);
  for (const std::string kernel : {"integer", "dequantised-gemm"}) {
    const auto got = DescriptorIndex(map, int8_config(1, kernel)).knn(queries, k);
    std::size_t common = 0, first = 0;
    for (int j = 0; j < nq; ++j) {
      std::set<std::uint32_t> w;
      for (const Neighbor& nb : want[std::size_t(j)]) w.insert(nb.index);
      for (const Neighbor& nb : got[std::size_t(j)]) common += w.count(nb.index);
      first += got[std::size_t(j)][0].index == want[std::size_t(j)][0].index ? 1 : 0;
    }
    const double recall = double(common) / double(nq * k);
    INFO(kernel << ": recall@64 against float " << recall << ", same first neighbour " << first << " of " << nq);
    WARN(kernel << ": recall@64 against float " << recall << ", same first neighbour " << first << " of " << nq);
    CHECK(recall >= 0.985);
    CHECK(first == std::size_t(nq));
  }
}

TEST_CASE("int8 index: floats until the fit size, then codes; add clamps, counts and refits", "[recognition][int8]") {
  std::mt19937 rng(13);
  const int dim = 16;
  DescriptorIndexConfig c = int8_config(100);
  c.int8_refit_growth = 2.0;
  DescriptorIndex index(dim, c);
  const DescriptorMatrix first = gaussian(dim, 100, rng);
  for (int i = 0; i < 99; ++i) index.add(first.col(i));
  CHECK(index.int8());
  CHECK_FALSE(index.quantised());
  CHECK(index.bytes_per_descriptor() == 4 * std::size_t(dim));
  CHECK(index.descriptor(98) == first.col(98));  // exact while float
  index.add(first.col(99));
  REQUIRE(index.quantised());
  CHECK(index.bytes_per_descriptor() == std::size_t(dim));
  CHECK(index.quantiser().lo().isApprox(first.rowwise().minCoeff().transpose().eval()));
  CHECK((index.descriptor(42) - first.col(42)).norm() <= index.quantiser().error_bound() * 1.0001f);
  CHECK(index.values_clamped() == 0);

  // Values in range: no clamps, no refit even past the growth factor.
  for (int i = 0; i < 120; ++i) index.add(first.col(i % 100));
  CHECK(index.values_clamped() == 0);
  CHECK(index.refits() == 0);
  // Beyond it: clamped and counted, stored at the range's end.
  Eigen::VectorXf far = first.col(0);
  far[3] = 50.f;
  const float old_hi = index.quantiser().hi()[3];
  const std::uint32_t at = index.add(far);
  CHECK(index.values_clamped() == 1);
  CHECK(index.refits() == 1);  // 221 >= 2 x 100 with a clamp since the fit: refitted at once
  CHECK(index.quantiser().hi()[3] == Approx(50.f));
  // The clamped value stays at the old end of the range (the original is not kept): wrong, and counted.
  CHECK(std::abs(index.descriptor(at)[3] - old_hi) <= 0.5001f * index.quantiser().scale[3]);
  // A later value there is stored within half a step.
  const std::uint32_t at2 = index.add(far);
  CHECK(std::abs(index.descriptor(at2)[3] - 50.f) <= 0.5001f * index.quantiser().scale[3]);
  CHECK(index.values_clamped() == 1);
  // After the refit the range covers 50; old entries moved by at most half of each step.
  const DescriptorMatrix again = first;
  for (int i : {0, 42, 99}) {
    const Eigen::VectorXf err = (index.descriptor(std::uint32_t(i)) - first.col(i)).cwiseAbs();
    // One quantisation and one re-encoding: half the old step plus half the new one.
    CHECK((err.array() <= 1.0001f * index.quantiser().scale.array() + 1e-6f).all());
  }
  CHECK_THROWS_AS(index.add(Eigen::VectorXf::Constant(dim, std::numeric_limits<float>::quiet_NaN())), InputError);
  CHECK_THROWS_AS(index.add(Eigen::VectorXf::Zero(dim + 1)), InputError);

  SECTION("set() re-encodes; the exact copy of an entry is its first neighbour") {
    index.set(5, first.col(77));
    const auto r = index.knn(first.col(77), 3);
    CHECK((r[0][0].index == 5 || r[0][0].index == 77 || r[0][0].index == 177));
    CHECK(r[0][0].distance <= index.quantiser().error_bound() + 1e-4f);
  }
  SECTION("refit never: clamps are only counted") {
    DescriptorIndexConfig never = c;
    never.int8_refit_growth = 0;
    DescriptorIndex idx(first, never);
    for (int i = 0; i < 300; ++i) idx.add(far);
    CHECK(idx.values_clamped() == 300);
    CHECK(idx.refits() == 0);
  }
  SECTION("subset keeps the quantiser and the codes") {
    const DescriptorIndex sub = index.subset({7, 3, 200});
    REQUIRE(sub.size() == 3);
    CHECK(sub.quantised());
    CHECK(sub.quantiser().scale == index.quantiser().scale);
    std::vector<std::int8_t> a(dim), b(dim);
    sub.codes(2, a.data());
    index.codes(200, b.data());
    CHECK(a == b);
    CHECK(sub.descriptor(0) == index.descriptor(7));
  }
  SECTION("from_codes gives the same index") {
    std::vector<std::int8_t> all(index.size() * dim);
    for (std::uint32_t i = 0; i < index.size(); ++i) index.codes(i, all.data() + std::size_t(i) * dim);
    const DescriptorIndex back = DescriptorIndex::from_codes(index.quantiser(), all, c, index.values_clamped());
    REQUIRE(back.size() == index.size());
    CHECK(back.values_clamped() == index.values_clamped());
    const DescriptorMatrix q = gaussian(dim, 5, rng);
    const auto r1 = index.knn(q, 10), r2 = back.knn(q, 10);
    for (std::size_t j = 0; j < 5; ++j)
      for (std::size_t r = 0; r < 10; ++r) {
        CHECK(r1[j][r].index == r2[j][r].index);
        CHECK(r1[j][r].distance == r2[j][r].distance);
      }
    DescriptorQuantiser bad = index.quantiser();
    bad.scale[0] = -2.f;
    CHECK_THROWS_WITH(DescriptorIndex::from_codes(bad, all, c), Catch::Contains("negative scale"));
    all.pop_back();
    CHECK_THROWS_AS(DescriptorIndex::from_codes(index.quantiser(), all, c), InputError);
  }
  SECTION("a bad storage config is a ConfigError") {
    DescriptorIndexConfig bad = c;
    bad.descriptor_storage = "int4";
    CHECK_THROWS_AS(DescriptorIndex(4, bad), ConfigError);
    bad = c;
    bad.int8_refit_growth = 1.05;
    CHECK_THROWS_AS(DescriptorIndex(4, bad), ConfigError);
  }
}

TEST_CASE("int8 index: allowed mask, k beyond the map, same input same output", "[recognition][int8]") {
  std::mt19937 rng(17);
  const DescriptorMatrix map = gaussian(64, 300, rng);
  const DescriptorIndex a(map, int8_config()), b(map, int8_config());
  std::vector<std::uint8_t> allowed(300, 0);
  for (int i = 0; i < 300; i += 4) allowed[std::size_t(i)] = 1;
  const DescriptorMatrix q = map.leftCols(10);
  const auto ra = a.knn(q, 500, allowed, 3), rb = b.knn(q, 500, allowed, 7);
  for (std::size_t j = 0; j < 10; ++j) {
    REQUIRE(ra[j].size() == 75);
    for (std::size_t r = 0; r < 75; ++r) {
      CHECK(allowed[ra[j][r].index] == 1);
      CHECK(ra[j][r].index == rb[j][r].index);
      CHECK(ra[j][r].distance == rb[j][r].distance);
      if (r > 0) CHECK(ra[j][r - 1].distance <= ra[j][r].distance);
    }
  }
  CHECK(ra[0][0].index == 0);  // the query is entry 0 itself
  CHECK(ra[4][0].index == 4);
}

TEST_CASE("segment map with int8 storage: compaction keeps the codes; size report counts bytes", "[recognition][int8]") {
  std::mt19937 rng(19);
  SegmentMapConfig c;
  c.duplicate_distance_m = 1.0;
  c.descriptors = int8_config(64);
  SegmentMap map(32, c);
  const DescriptorMatrix d = gaussian(32, 3000, rng);
  // Every segment at one of 1000 places: later ones (as large) replace earlier ones, and the map compacts.
  for (int i = 0; i < 3000; ++i) {
    MapSegment s;
    s.id = std::uint64_t(i);
    s.centroid = Eigen::Vector3d(10.0 * (i % 1000), 0, 0);
    s.num_points = 10;
    map.insert(s, d.col(i));
    if (i == 2500) {
      // Compaction by hand: every live entry keeps its codes (its decoded descriptor, bit for bit).
      REQUIRE(map.descriptors().quantised());
      std::map<std::uint64_t, Eigen::VectorXf> before;
      for (std::uint32_t k = 0; k < map.slots(); ++k)
        if (map.alive(k)) before[map.entry(k).id] = map.descriptor(k);
      const DescriptorQuantiser q = map.descriptors().quantiser();
      const std::size_t clamped = map.descriptors().values_clamped();
      map.compact();
      REQUIRE(map.slots() == map.size());
      REQUIRE(before.size() == map.size());
      CHECK(map.descriptors().quantiser().scale == q.scale);
      CHECK(map.descriptors().quantiser().zero == q.zero);
      CHECK(map.descriptors().values_clamped() == clamped);
      for (std::uint32_t k = 0; k < map.slots(); ++k) CHECK(map.descriptor(k) == before.at(map.entry(k).id));
    }
  }
  REQUIRE(map.size() == 1000);
  CHECK(map.descriptors().quantised());
  // Fitted at 64 entries: later values beyond that range were clamped (counted) and the quantiser refitted.
  CHECK(map.descriptors().values_clamped() > 0);
  CHECK(map.descriptors().refits() >= 3);
  // Entries added after the last refit with no clamp are within half a step.
  const DescriptorQuantiser& q = map.descriptors().quantiser();
  std::size_t within = 0;
  for (std::uint32_t i = 0; i < map.slots(); ++i) {
    if (!map.alive(i)) continue;
    within += ((map.descriptor(i) - d.col(int(map.entry(i).id))).cwiseAbs().array() <= 1.0001f * q.scale.array()).all();
  }
  // (Most entries: the others were clamped before a refit, or re-encoded by one.)
  CHECK(within >= 900);
  const MapSizeReport rep = map.size_report();
  CHECK(rep.descriptor_bytes == 1000 * (32 + 36));
}
