// segmap-train end to end: HDF5 in, metrics, checkpoints, model out; resume; config files.

#include <filesystem>
#include <sstream>

#include <catch2/catch.hpp>

#include "segmap/description/cnn_descriptor.hpp"
#include "segmap/io/atomic_file.hpp"
#include "synthetic.hpp"
#include "test_support.hpp"

using namespace segmap;

namespace {
const char* kTinyYaml = R"(preprocessing: {grid_x: 8, grid_y: 8, grid_z: 8}
model: {architecture: custom, conv1_filters: 4, conv2_filters: 8, conv3_filters: 8, fc_size: 32,
        descriptor_size: 16, decoder_channels: 4, semantic_hidden: 8}
semantic: {epochs: 3}
epochs: 2
batch_size: 8
learning_rate: 0.003
threads: 1
seed: 3
)";
}  // namespace

TEST_CASE("segmap-train trains from HDF5, writes metrics and a model, and resumes", "[trainer][app][e2e]") {
  test::TempDir dir("segmap-train-app");
  dataset::write_hdf5(dir / "train.h5", test::synthetic_dataset(4, 5, 1));
  test::write_text(dir / "tiny.yaml", kTinyYaml);
  const std::string base = test::app_path("segmap-train") + " --config " + (dir / "tiny.yaml").string() +
                           " --data " + (dir / "train.h5").string() + " --out " + (dir / "run").string() + " --no-plot";
  const auto r1 = test::run_command(base + " --epochs 1");
  INFO(r1.output);
  REQUIRE(r1.exit_code == 0);
  CHECK_THAT(r1.output, Catch::Contains("samples/s"));
  CHECK_THAT(r1.output, Catch::Contains("waiting for data"));
  CHECK_THAT(r1.output, Catch::Contains("semantic head: train acc"));
  CHECK(std::filesystem::exists(dir / "run" / "checkpoints" / "epoch-0001" / "model.pt"));
  CHECK(std::filesystem::exists(dir / "run" / "config.yaml"));
  const std::string config1 = io::read_file(dir / "run" / "config.yaml");

  // A --resume whose settings the checkpoint rejects (another architecture) leaves config.yaml alone.
  const auto bad = test::run_command(base + " --resume --set model.descriptor_size=8");
  CHECK(bad.exit_code != 0);
  CHECK(io::read_file(dir / "run" / "config.yaml") == config1);

  const auto r2 = test::run_command(base + " --resume");
  INFO(r2.output);
  REQUIRE(r2.exit_code == 0);
  CHECK_THAT(r2.output, Catch::Contains("resumed after epoch 1"));
  const std::string csv = io::read_file(dir / "run" / "metrics.csv");
  CHECK(std::count(csv.begin(), csv.end(), '\n') == 3);  // header + 2 epochs

  const description::CnnDescriber d(dir / "run" / "model.pt");
  CHECK(d.has_semantic_head());
  const auto one = d.describe({test::synthetic_dataset(1, 1, 0).observations[0].points});
  CHECK(one.rows() == 16);
  CHECK(one.cols() == 1);
}

TEST_CASE("segmap-train reports bad input in one line", "[trainer][app][e2e]") {
  test::TempDir dir("segmap-train-bad");
  test::write_text(dir / "bad.h5", "not hdf5");
  auto r = test::run_command(test::app_path("segmap-train") + " --data " + (dir / "bad.h5").string() + " --out " +
                             (dir / "run").string());
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Catch::Contains("bad.h5"));
  r = test::run_command(test::app_path("segmap-train") + " --set model.fc_sise=3 --print-config");
  CHECK(r.exit_code == 1);
  CHECK_THAT(r.output, Catch::Contains("fc_size"));
  // Shorthand flags go through the config's range checks: below range is an error naming the flag.
  for (const std::string flag : {"--epochs -1", "--batch-size -4", "--threads -2", "--seed -1", "--batch-size 0"}) {
    r = test::run_command(test::app_path("segmap-train") + " " + flag + " --print-config");
    INFO(flag << ": " << r.output);
    CHECK(r.exit_code == 1);
    CHECK_THAT(r.output, Catch::Contains(flag + ": config key"));
  }
  r = test::run_command(test::app_path("segmap-train") + " --epochs 3 --print-config");
  CHECK(r.exit_code == 0);
  CHECK_THAT(r.output, Catch::Contains("\nepochs: 3\n"));
}

TEST_CASE("every config in configs/train loads", "[trainer][app][e2e]") {
  std::size_t n = 0;
  for (const auto& e : std::filesystem::directory_iterator(std::string(SEGMAP_SOURCE_DIR) + "/configs/train")) {
    if (e.path().extension() != ".yaml") continue;
    const auto r = test::run_command(test::app_path("segmap-train") + " --config " + e.path().string() + " --print-config");
    INFO(e.path() << ": " << r.output);
    CHECK(r.exit_code == 0);
    ++n;
  }
  CHECK(n >= 8);  // segmap, segmap-paper, segmap-long, segmini, classification, autoencoder, triplet, semantics
}

TEST_CASE("Python's torch.jit.load reads the exported model (when python3-torch is installed)", "[trainer][app][e2e]") {
  if (test::run_command("python3 -c 'import torch' 2>/dev/null").exit_code != 0) {
    WARN("python3-torch is not installed: skipping the Python interop test (apt-get install python3-torch)");
    return;
  }
  test::TempDir dir("segmap-python");
  dataset::write_hdf5(dir / "train.h5", test::synthetic_dataset(3, 4, 0));
  test::write_text(dir / "tiny.yaml", kTinyYaml);
  const auto r = test::run_command(test::app_path("segmap-train") + " --config " + (dir / "tiny.yaml").string() +
                                   " --data " + (dir / "train.h5").string() + " --out " + (dir / "run").string() +
                                   " --no-plot --quiet --epochs 1");
  REQUIRE(r.exit_code == 0);
  description::CnnDescriberConfig dc;
  dc.optimize = false;
  const description::CnnDescriber cnn(dir / "run" / "model.pt", dc);
  const auto data = test::synthetic_dataset(2, 1, 0);
  const auto& pre = cnn.preprocessing();
  std::vector<float> vox(2 * pre.cells()), sc(6);
  for (int i = 0; i < 2; ++i) {
    const auto s = description::voxelize_segment(data.observations[i].points, pre, &vox[i * pre.cells()]);
    for (int k = 0; k < 3; ++k) sc[i * 3 + k] = s[k];
  }
  io::write_file_atomic(dir / "vox.bin", vox.data(), vox.size() * sizeof(float));
  io::write_file_atomic(dir / "sc.bin", sc.data(), sc.size() * sizeof(float));
  const auto d = cnn.describe_voxels(vox.data(), sc.data(), 2);
  test::write_text(dir / "load.py",
                   "import sys, torch\n"
                   "m = torch.jit.load(sys.argv[1])\n"
                   "n = 2 * m.grid_x * m.grid_y * m.grid_z\n"
                   "x = torch.from_file(sys.argv[2], size=n, dtype=torch.float32)"
                   ".reshape(2, 1, m.grid_x, m.grid_y, m.grid_z)\n"
                   "s = torch.from_file(sys.argv[3], size=6, dtype=torch.float32).reshape(2, 3)\n"
                   "m.eval()\n"
                   "with torch.no_grad():\n"
                   "    print(' '.join(repr(v) for v in m.describe(x, s).flatten().tolist()))\n");
  const auto py = test::run_command("python3 " + (dir / "load.py").string() + " " + (dir / "run" / "model.pt").string() +
                                    " " + (dir / "vox.bin").string() + " " + (dir / "sc.bin").string());
  INFO(py.output);
  REQUIRE(py.exit_code == 0);
  std::istringstream is(py.output);
  for (Eigen::Index i = 0; i < d.size(); ++i) {
    double v = 0;
    is >> v;
    CHECK(v == Approx(d.data()[i]).margin(1e-5));
  }
}
