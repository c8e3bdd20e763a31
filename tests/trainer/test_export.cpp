// Export and deployment: libsegmap's CnnDescriber loads what the trainer exports and gives the
// trainer's eval-mode outputs, through the same preprocessing; bad files are clear errors.

#include "torch_catch.hpp"  // first: see there

#include <fstream>
#include <limits>


#include "segmap/common/error.hpp"
#include "segmap/description/cnn_descriptor.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/trainer/augmentation.hpp"
#include "segmap/trainer/batches.hpp"
#include "segmap/trainer/model.hpp"
#include "synthetic.hpp"
#include "test_support.hpp"
#include "tiny_config.hpp"

using namespace segmap;
using namespace segmap::trainer;

namespace {

// A model with non-trivial weights and batch-norm statistics: a few training-mode passes.
torch::jit::Module trained_in_memory(const TrainConfig& cfg, const dataset::SegmentDataset& data) {
  auto m = build_model(cfg, data.num_classes);
  at::NoGradGuard ng;
  for (auto p : m.parameters()) p.add_(at::randn_like(p) * 0.05);
  m.train(true);
  Batch b;
  std::vector<std::uint32_t> all(data.observations.size());
  for (std::uint32_t i = 0; i < all.size(); ++i) all[i] = i;
  build_batch(data, all, cfg.preprocessing, &cfg.augmentation, 5, b);
  for (int i = 0; i < 3; ++i) encode(m, voxels_tensor(b, cfg.preprocessing), scales_tensor(b));
  m.train(false);
  return m;
}

// A [n, d] tensor as the CnnDescriber returns it: d x n, a column per segment (the same bytes).
DescriptorMatrix to_matrix(const at::Tensor& t) {
  const at::Tensor c = t.contiguous();
  DescriptorMatrix m(c.size(1), c.size(0));
  std::memcpy(m.data(), c.data_ptr<float>(), sizeof(float) * static_cast<std::size_t>(c.numel()));
  return m;
}

}  // namespace

TEST_CASE("exported model loaded by libsegmap gives the in-memory eval-mode outputs", "[trainer]") {
  const auto data = test::synthetic_dataset(4, 3, 1);
  const auto cfg = test::tiny_config();
  auto m = trained_in_memory(cfg, data);
  test::TempDir dir("segmap-export");
  save_module(m, dir / "model.pt");

  // The trainer's path: its batch builder (the one used for training batches) and the module.
  std::vector<std::uint32_t> all(data.observations.size());
  for (std::uint32_t i = 0; i < all.size(); ++i) all[i] = i;
  Batch b;
  build_batch(data, all, cfg.preprocessing, nullptr, 0, b);
  at::Tensor d_ref, rec_ref, sem_ref;
  {
    at::NoGradGuard ng;
    d_ref = encode(m, voxels_tensor(b, cfg.preprocessing), scales_tensor(b));
    rec_ref = call(m, "reconstruct", d_ref).contiguous();
    sem_ref = call(m, "classify", d_ref);
  }
  // The deployment path: raw points in, libsegmap's preprocessing inside.
  std::vector<std::vector<Eigen::Vector3f>> segments;
  for (const auto& o : data.observations) segments.push_back(o.points);

  SECTION("unoptimised: bit-identical") {
    description::CnnDescriberConfig dc;
    dc.optimize = false;
    dc.batch_size = 256;  // one pass, the same batch as the trainer's (GEMM blocking depends on the batch size)
    const description::CnnDescriber desc(dir / "model.pt", dc);
    CHECK(desc.descriptor_size() == cfg.model.descriptor_size);
    CHECK(desc.preprocessing().grid_x == 8);
    CHECK(desc.architecture() == "custom");
    const auto d = desc.describe(segments);
    CHECK(d == to_matrix(d_ref));
    const auto rec = desc.reconstruct(d);
    REQUIRE(rec.size() == static_cast<std::size_t>(rec_ref.numel()));
    CHECK(std::equal(rec.begin(), rec.end(), rec_ref.data_ptr<float>()));
    CHECK(desc.classify(d) == to_matrix(sem_ref));
    // The same voxels as the trainer's batch, given directly.
    CHECK(desc.describe_voxels(b.voxels.data(), b.scales.data(), b.size) == d);
  }
  SECTION("flip_average: the mean of the descriptors of the grid and of its 180-degree rotation") {
    description::CnnDescriberConfig dc;
    dc.optimize = false;
    dc.batch_size = 256;
    const description::CnnDescriber plain(dir / "model.pt", dc);
    dc.flip_average = true;
    const description::CnnDescriber averaged(dir / "model.pt", dc);
    // The oracle: the trainer's own 180-degree rotation of the voxel grid, described as it is.
    std::vector<float> rotated = b.voxels;
    for (std::size_t i = 0; i < b.size; ++i) rotate_grid_180(&rotated[i * cfg.preprocessing.cells()], cfg.preprocessing);
    const auto d0 = plain.describe_voxels(b.voxels.data(), b.scales.data(), b.size);
    const auto d1 = plain.describe_voxels(rotated.data(), b.scales.data(), b.size);
    const auto d = averaged.describe(segments);
    CHECK((d - 0.5f * (d0 + d1)).cwiseAbs().maxCoeff() <= 1e-6f * (1.f + d0.cwiseAbs().maxCoeff()));
    CHECK((d - d0).cwiseAbs().maxCoeff() > 1e-4f);  // the rotation changes the descriptor of this model
  }
  SECTION("frozen and optimised for inference: equal to float rounding") {
    const description::CnnDescriber desc(dir / "model.pt");
    const auto d = desc.describe(segments);
    const auto ref = to_matrix(d_ref);
    CHECK((d - ref).cwiseAbs().maxCoeff() <= 1e-4f * (1.f + ref.cwiseAbs().maxCoeff()));
    const auto s = desc.classify(ref);
    const auto sref = to_matrix(sem_ref);
    CHECK((s - sref).cwiseAbs().maxCoeff() <= 1e-4f * (1.f + sref.cwiseAbs().maxCoeff()));
  }
}

TEST_CASE("the descriptor layer: ReLU or linear, unit length when normalized, in the exported model too",
          "[trainer]") {
  const auto data = test::synthetic_dataset(4, 3, 1);
  std::vector<std::vector<Eigen::Vector3f>> segments;
  for (const auto& o : data.observations) segments.push_back(o.points);
  test::TempDir dir("segmap-export-descriptor");
  for (const bool relu : {true, false})
    for (const bool unit : {false, true}) {
      auto cfg = test::tiny_config();
      cfg.model.descriptor_relu = relu;
      cfg.model.normalize_descriptor = unit;
      auto m = trained_in_memory(cfg, data);
      save_module(m, dir / "model.pt");
      const description::CnnDescriber d(dir / "model.pt");
      const auto desc = d.describe(segments);
      INFO("relu " << relu << ", normalized " << unit);
      REQUIRE(desc.allFinite());
      if (relu) CHECK(desc.minCoeff() >= 0.0f);
      else CHECK(desc.minCoeff() < 0.0f);  // a linear layer of random weights has negative outputs
      REQUIRE(desc.cols() == Eigen::Index(segments.size()));
      for (Eigen::Index c = 0; c < desc.cols(); ++c) {
        const float n = desc.col(c).norm();
        if (unit) CHECK((n == Approx(1.0f).margin(1e-4) || n == 0.0f));
        else CHECK(n != Approx(1.0f).margin(1e-3));
      }
    }
}

TEST_CASE("corrupt, foreign and mismatched model files are clear errors", "[trainer]") {
  const auto cfg = test::tiny_config();
  test::TempDir dir("segmap-badmodel");
  auto m = build_model(cfg, 3);
  m.train(false);
  save_module(m, dir / "good.pt");

  CHECK_THROWS_WITH(description::CnnDescriber(dir / "missing.pt"), Catch::Contains("missing.pt: no such file"));

  test::write_text(dir / "garbage.pt", "this is not a model\n");
  CHECK_THROWS_AS(description::CnnDescriber(dir / "garbage.pt"), InputError);
  CHECK_THROWS_WITH(description::CnnDescriber(dir / "garbage.pt"), Catch::Contains("not a readable TorchScript"));

  const std::string bytes = io::read_file(dir / "good.pt");
  io::write_file_atomic(dir / "truncated.pt", bytes.substr(0, bytes.size() / 2));
  CHECK_THROWS_WITH(description::CnnDescriber(dir / "truncated.pt"), Catch::Contains("truncated.pt"));

  torch::jit::Module foreign("Foreign");
  foreign.register_attribute("training", c10::BoolType::get(), false);
  foreign.define("def forward(self, x: Tensor) -> Tensor:\n    return x\n");
  foreign.save((dir / "foreign.pt").string());
  CHECK_THROWS_WITH(description::CnnDescriber(dir / "foreign.pt"), Catch::Contains("not a segmap descriptor model"));

  auto edited = build_model(cfg, 3);
  edited.setattr("grid_x", int64_t{16});
  edited.save((dir / "edited.pt").string());
  CHECK_THROWS_WITH(description::CnnDescriber(dir / "edited.pt"), Catch::Contains("do not fit"));

  // A model whose weights went NaN (a diverged training, a damaged file) is refused on load.
  auto diverged = build_model(cfg, 3);
  {
    at::NoGradGuard ng;
    diverged.attr("fc1_w").toTensor()[0][0].fill_(std::numeric_limits<float>::quiet_NaN());  // one encoder weight
  }
  diverged.train(false);
  save_module(diverged, dir / "diverged.pt");
  CHECK_THROWS_AS(description::CnnDescriber(dir / "diverged.pt"), InputError);
  CHECK_THROWS_WITH(description::CnnDescriber(dir / "diverged.pt"), Catch::Contains("NaN or infinite"));
  CHECK_THROWS_WITH(description::CnnDescriber(dir / "diverged.pt"), Catch::Contains("diverged.pt"));

  const description::CnnDescriber good(dir / "good.pt");
  description::PreprocessingConfig other;  // 32 x 32 x 16
  CHECK_THROWS_AS(good.check_preprocessing_matches(other), ConfigError);
  CHECK_NOTHROW(good.check_preprocessing_matches(cfg.preprocessing));

  // Weights of a model with another descriptor layer (init_model, --resume) are refused, naming the key.
  auto relu_cfg = cfg;
  relu_cfg.model.descriptor_relu = !cfg.model.descriptor_relu;
  auto other_layer = build_model(relu_cfg, 3);
  CHECK_THROWS_WITH(copy_weights(m, other_layer, "good.pt"),
                    Catch::Contains("good.pt") && Catch::Contains("model.descriptor_relu"));
  auto same = build_model(cfg, 3);
  CHECK_NOTHROW(copy_weights(m, same, "good.pt"));
}

TEST_CASE("reconstruct_points puts the decoded grid back where the segment was", "[trainer]") {
  const auto data = test::synthetic_dataset(2, 2, 0);
  const auto cfg = test::tiny_config();
  auto m = trained_in_memory(cfg, data);
  test::TempDir dir("segmap-reconstruct");
  save_module(m, dir / "model.pt");
  const description::CnnDescriber d(dir / "model.pt");
  const auto& p = d.preprocessing();
  // A segment far from the origin, rotated: the reconstruction must come back to it.
  std::vector<Eigen::Vector3f> seg;
  for (const auto& q : data.observations[0].points)
    seg.emplace_back(0.8f * q.x() - 0.6f * q.y() + 40.f, 0.6f * q.x() + 0.8f * q.y() - 25.f, q.z() + 2.f);
  const auto desc = d.describe({seg});
  const std::vector<const std::vector<Eigen::Vector3f>*> segs{&seg};

  // Every cell (threshold below 0): the grid's cell centres, symmetric about the segment's centroid.
  const auto all = d.reconstruct_points(segs, desc, -1.f);
  REQUIRE(all.size() == 1);
  REQUIRE(all[0].size() == p.cells());
  Eigen::Vector3d mean = Eigen::Vector3d::Zero(), centroid = Eigen::Vector3d::Zero();
  for (const auto& q : all[0]) mean += q.cast<double>();
  for (const auto& q : seg) centroid += q.cast<double>();
  mean /= double(all[0].size());
  centroid /= double(seg.size());
  CHECK((mean - centroid).norm() < 1e-3);
  // In the segment's aligned frame the cells tile the grid box of its voxel sides.
  const auto a = description::compute_alignment(seg, p.align);
  const auto aligned_seg = description::apply_alignment(seg, a);
  const Eigen::Vector3f s = description::voxel_scales(aligned_seg, p);
  const auto aligned = description::apply_alignment(all[0], a);
  Eigen::Vector3f lo = aligned[0], hi = aligned[0];
  for (const auto& q : aligned) lo = lo.cwiseMin(q), hi = hi.cwiseMax(q);
  const Eigen::Vector3f n(float(p.grid_x), float(p.grid_y), float(p.grid_z));
  CHECK(((hi - lo) - (n - Eigen::Vector3f::Ones()).cwiseProduct(s)).cwiseAbs().maxCoeff() < 1e-3f);
  // The decoded probability decides: nothing is above 1.
  CHECK(d.reconstruct_points(segs, desc, 1.f)[0].empty());
  // The default threshold keeps exactly the cells the decoder puts above 0.5.
  const auto occ = d.reconstruct(desc);
  std::size_t above = 0;
  for (float v : occ) above += v > 0.5f;
  CHECK(d.reconstruct_points(segs, desc)[0].size() == above);
  // Threshold 0: as many cells as the segment occupies, the most probable ones.
  const auto own = description::voxelize_segment(seg, p);
  std::size_t n_own = 0;
  for (float v : own.occupancy) n_own += v > 0.5f;
  const auto top = d.reconstruct_points(segs, desc, 0.f)[0];
  CHECK(top.size() == n_own);
  std::vector<float> sorted(occ.begin(), occ.end());
  std::sort(sorted.begin(), sorted.end(), std::greater<float>());
  CHECK(d.reconstruct_points(segs, desc, sorted[n_own - 1] - 1e-7f)[0].size() >= n_own);

  // The mesh at the same cut encloses exactly the kept cells: every kept cell centre is inside
  // the mesh's bounding box, every vertex within one voxel diagonal of a kept cell centre.
  std::vector<description::Mesh> meshes;
  const auto pts = d.reconstruct_points(segs, desc, 0.f, &meshes);
  REQUIRE(meshes.size() == 1);
  REQUIRE(!meshes[0].triangles.empty());
  const float diag = s.norm();
  for (const auto& v : meshes[0].vertices) {
    float best = 1e9f;
    for (const auto& q : pts[0]) best = std::min(best, (v - q).norm());
    REQUIRE(best <= diag);
  }
  for (const auto& t : meshes[0].triangles)
    for (std::uint32_t k : t) REQUIRE(k < meshes[0].vertices.size());
}
