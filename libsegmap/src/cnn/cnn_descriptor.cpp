#include "segmap/description/cnn_descriptor.hpp"

#include <algorithm>
#include <cmath>
#include <functional>
#include <cstring>
#include <mutex>

#include <ATen/Parallel.h>
#include <torch/script.h>

#include "segmap/io/atomic_file.hpp"
#include "segmap/common/allocator.hpp"
#include "segmap/common/error.hpp"

namespace segmap::description {

struct CnnDescriber::Impl {
  torch::jit::Module module;
  PreprocessingConfig pre;
  CnnDescriberConfig cfg;
  int descriptor_size = 0;
  std::string architecture, source;
  bool decoder = false, semantic = false;
  mutable std::mutex mutex;  // torch::jit::Module methods are not re-entrant for one instance's state

  torch::jit::IValue attr(const char* name) const {
    if (!module.hasattr(name))
      throw InputError(source + ": the model has no attribute '" + name +
                       "' (exported by another version of segmap-train?)");
    return module.attr(name);
  }
  at::Tensor run(const char* method, std::vector<torch::jit::IValue> args) const {
    try {
      return const_cast<torch::jit::Module&>(module).get_method(method)(std::move(args)).toTensor();
    } catch (const c10::Error& e) {
      throw InputError(source + ": running the model's " + method + " failed: " + e.what_without_backtrace());
    }
  }
};

namespace {
// A [n, d] tensor as d x n columns (the same bytes).
DescriptorMatrix to_matrix(const at::Tensor& t) {
  const at::Tensor c = t.contiguous().to(at::kFloat);
  DescriptorMatrix m(c.size(1), c.size(0));
  std::memcpy(m.data(), c.data_ptr<float>(), sizeof(float) * static_cast<std::size_t>(c.numel()));
  return m;
}
}  // namespace

CnnDescriber::CnnDescriber(const std::filesystem::path& model, const CnnDescriberConfig& cfg)
    : impl_(std::make_unique<Impl>()) {
  auto& im = *impl_;
  im.cfg = cfg;
  im.source = model.string();
  io::require_regular_file(model);
  try {
    im.module = torch::jit::load(im.source);
  } catch (const std::exception& e) {
    std::string what = e.what();
    if (const auto* ce = dynamic_cast<const c10::Error*>(&e)) what = ce->what_without_backtrace();
    throw InputError(im.source + ": not a readable TorchScript model (corrupt or truncated file?): " + what);
  }
  if (!im.module.hasattr("format") || !im.module.attr("format").isString() ||
      im.module.attr("format").toStringRef() != "segmap-cnn-1")
    throw InputError(im.source + ": a TorchScript file, but not a segmap descriptor model "
                     "(attribute format != 'segmap-cnn-1')");
  im.pre.grid_x = static_cast<int>(im.attr("grid_x").toInt());
  im.pre.grid_y = static_cast<int>(im.attr("grid_y").toInt());
  im.pre.grid_z = static_cast<int>(im.attr("grid_z").toInt());
  im.pre.min_voxel_m = im.attr("min_voxel_m").toDouble();
  im.pre.align = im.attr("align").toBool();
  try {
    check_preprocessing(im.pre);
  } catch (const ConfigError& e) {
    throw InputError(im.source + ": the model stores an unusable grid: " + e.what());
  }
  im.descriptor_size = static_cast<int>(im.attr("descriptor_size").toInt());
  im.architecture = im.attr("architecture").toStringRef();
  im.decoder = im.attr("decoder_trained").toBool();
  im.semantic = im.attr("semantic_trained").toBool();
  for (const char* method : {"describe", "reconstruct", "classify"})
    if (!im.module.find_method(method))
      throw InputError(im.source + ": the model has no method '" + method + "'");
  // The first-layer weights must fit the stored grid: catches a file whose attributes were edited.
  const at::Tensor fc1 = im.module.attr("fc1_w").toTensor();
  const auto& ref = im.module.attr("conv3_w").toTensor();
  const int64_t expected_in = ref.size(0) * (im.pre.grid_x / 4) * (im.pre.grid_y / 4) * (im.pre.grid_z / 4) + 3;
  if (fc1.size(1) != expected_in)
    throw InputError(im.source + ": the network's weights do not fit its stored grid " +
                     std::to_string(im.pre.grid_x) + "x" + std::to_string(im.pre.grid_y) + "x" +
                     std::to_string(im.pre.grid_z));

  if (cfg.threads > 0) at::set_num_threads(cfg.threads);
  if (cfg.tune_allocator) tune_allocator_for_tensors();
  im.module.eval();
  if (cfg.optimize) {
    try {
      im.module = torch::jit::freeze(im.module, std::vector<std::string>{"describe", "reconstruct", "classify"});
      im.module = torch::jit::optimize_for_inference(im.module, {"describe", "reconstruct", "classify"});
    } catch (const c10::Error& e) {
      throw InputError(im.source + ": optimising the model for inference failed (set optimize: false): " +
                       e.what_without_backtrace());
    }
  }
  // A model with non-finite weights (a diverged training, a file damaged in the middle) describes every
  // segment as NaN, and NaN distances would pass downstream as matches: refuse it on a probe segment.
  std::vector<std::vector<Eigen::Vector3f>> probe(1);
  for (int i = 0; i < 400; ++i)
    probe[0].emplace_back(0.1f * float(i % 20), 0.05f * float((i / 20) % 10), 0.5f * float(i / 200));
  if (!describe(probe).allFinite())
    throw InputError(im.source + ": the model describes a probe segment with NaN or infinite values "
                     "(non-finite weights: a diverged training or a damaged file)");
}

CnnDescriber::~CnnDescriber() = default;
CnnDescriber::CnnDescriber(CnnDescriber&&) noexcept = default;
CnnDescriber& CnnDescriber::operator=(CnnDescriber&&) noexcept = default;

const PreprocessingConfig& CnnDescriber::preprocessing() const { return impl_->pre; }
int CnnDescriber::descriptor_size() const { return impl_->descriptor_size; }
std::string CnnDescriber::architecture() const { return impl_->architecture; }
bool CnnDescriber::has_decoder() const { return impl_->decoder; }
bool CnnDescriber::has_semantic_head() const { return impl_->semantic; }

void CnnDescriber::check_preprocessing_matches(const PreprocessingConfig& e) const {
  const auto& p = impl_->pre;
  if (e.grid_x != p.grid_x || e.grid_y != p.grid_y || e.grid_z != p.grid_z ||
      std::abs(e.min_voxel_m - p.min_voxel_m) > 1e-9 || e.align != p.align)
    throw ConfigError(impl_->source + ": the model was trained on a " + std::to_string(p.grid_x) + "x" +
                      std::to_string(p.grid_y) + "x" + std::to_string(p.grid_z) + " grid with min voxel " +
                      std::to_string(p.min_voxel_m) + " m; the configuration asks for " +
                      std::to_string(e.grid_x) + "x" + std::to_string(e.grid_y) + "x" + std::to_string(e.grid_z) +
                      " with " + std::to_string(e.min_voxel_m) + " m");
}

DescriptorMatrix CnnDescriber::describe_voxels(const float* voxels, const float* scales, std::size_t n) const {
  const auto& p = impl_->pre;
  DescriptorMatrix out(impl_->descriptor_size, static_cast<Eigen::Index>(n));
  const std::size_t bs = static_cast<std::size_t>(impl_->cfg.batch_size), cells = p.cells();
  std::lock_guard<std::mutex> lock(impl_->mutex);
  c10::InferenceMode guard;
  for (std::size_t i = 0; i < n; i += bs) {
    const int64_t m = static_cast<int64_t>(std::min(bs, n - i));
    const at::Tensor x = at::from_blob(const_cast<float*>(voxels + i * cells), {m, 1, p.grid_x, p.grid_y, p.grid_z},
                                       at::kFloat);
    const at::Tensor s = at::from_blob(const_cast<float*>(scales + i * 3), {m, 3}, at::kFloat);
    at::Tensor d = impl_->run("describe", {x, s});
    if (impl_->cfg.flip_average) d = 0.5 * (d + impl_->run("describe", {at::flip(x, {2, 3}).contiguous(), s}));
    out.middleCols(static_cast<Eigen::Index>(i), m) = to_matrix(d);
  }
  return out;
}

DescriptorMatrix CnnDescriber::describe(const std::vector<std::vector<Eigen::Vector3f>>& segments) const {
  const auto& p = impl_->pre;
  std::vector<float> vox(segments.size() * p.cells()), sc(segments.size() * 3);
  for (std::size_t i = 0; i < segments.size(); ++i) {
    const Eigen::Vector3f s = voxelize_segment(segments[i], p, &vox[i * p.cells()]);
    for (int k = 0; k < 3; ++k) sc[i * 3 + k] = s[k];
  }
  return describe_voxels(vox.data(), sc.data(), segments.size());
}

std::vector<float> CnnDescriber::reconstruct(const DescriptorMatrix& d) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  c10::InferenceMode guard;
  const at::Tensor in = at::from_blob(const_cast<float*>(d.data()), {d.cols(), d.rows()}, at::kFloat);
  const at::Tensor r = impl_->run("reconstruct", {in}).contiguous();
  return std::vector<float>(r.data_ptr<float>(), r.data_ptr<float>() + r.numel());
}

std::vector<std::vector<Eigen::Vector3f>> CnnDescriber::reconstruct_points(
    const std::vector<const std::vector<Eigen::Vector3f>*>& segments, const DescriptorMatrix& d, float threshold,
    std::vector<Mesh>* meshes) const {
  if (!has_decoder()) throw InputError(impl_->source + ": the model has no decoder: nothing to reconstruct");
  if (static_cast<std::size_t>(d.cols()) != segments.size())
    throw InputError("reconstruct_points: " + std::to_string(d.cols()) + " descriptors for " +
                     std::to_string(segments.size()) + " segments");
  const auto& p = impl_->pre;
  const std::size_t cells = p.cells(), bs = static_cast<std::size_t>(impl_->cfg.batch_size);
  std::vector<std::vector<Eigen::Vector3f>> out(segments.size());
  if (meshes) meshes->assign(segments.size(), Mesh{});
  for (std::size_t i = 0; i < segments.size(); i += bs) {
    const auto m = static_cast<Eigen::Index>(std::min(bs, segments.size() - i));
    const std::vector<float> occ = reconstruct(d.middleCols(static_cast<Eigen::Index>(i), m));
    for (Eigen::Index k = 0; k < m; ++k) {
      const auto& pts = *segments[i + static_cast<std::size_t>(k)];
      const Alignment a = compute_alignment(pts, p.align);
      const auto aligned = apply_alignment(pts, a);
      const float* prob = occ.data() + static_cast<std::size_t>(k) * cells;
      float t = threshold;
      Eigen::Vector3f scales;
      if (t == 0.f) {  // as many cells as the segment occupies: the most probable ones
        std::vector<float> own(cells);
        scales = voxelize_aligned(aligned, p, own.data());
        const auto n_occ = static_cast<std::size_t>(std::count(own.begin(), own.end(), 1.f));
        if (n_occ == 0) continue;
        std::vector<float> sorted(prob, prob + cells);
        std::nth_element(sorted.begin(), sorted.begin() + static_cast<std::ptrdiff_t>(n_occ - 1), sorted.end(),
                         std::greater<float>());
        // Cells strictly above the k-th largest probability, plus enough of those equal to it.
        t = std::nextafter(sorted[n_occ - 1], -1.f);
      } else {
        scales = voxel_scales(aligned, p);
      }
      out[i + static_cast<std::size_t>(k)] = undo_alignment(occupied_cell_centres(prob, scales, p, t), a);
      if (meshes) {
        Mesh& mesh = (*meshes)[i + static_cast<std::size_t>(k)];
        mesh = isosurface(prob, scales, p, t);
        mesh.vertices = undo_alignment(mesh.vertices, a);
      }
    }
  }
  return out;
}

DescriptorMatrix CnnDescriber::classify(const DescriptorMatrix& d) const {
  std::lock_guard<std::mutex> lock(impl_->mutex);
  c10::InferenceMode guard;
  const at::Tensor in = at::from_blob(const_cast<float*>(d.data()), {d.cols(), d.rows()}, at::kFloat);
  return to_matrix(impl_->run("classify", {in}));
}

}  // namespace segmap::description
