#include "segmap/trainer/model.hpp"

#include <cmath>
#include <system_error>

#include "segmap/common/error.hpp"
#include "segmap/io/atomic_file.hpp"

namespace segmap::trainer {

namespace {

// The one definition of the networks' computations. Sizes come from the tensors' shapes and
// the integer attributes, so SegMap, SegMini and test-sized networks share it.
const char* kSource = R"JIT(
def encode(self, x: Tensor, scales: Tensor) -> Tensor:
    h = torch.relu(torch.conv3d(x, self.conv1_w, self.conv1_b, [1, 1, 1], [1, 1, 1]))
    h = torch.max_pool3d(h, [2, 2, 2], [2, 2, 2])
    h = torch.relu(torch.conv3d(h, self.conv2_w, self.conv2_b, [1, 1, 1], [1, 1, 1]))
    h = torch.max_pool3d(h, [2, 2, 2], [2, 2, 2])
    h = torch.relu(torch.conv3d(h, self.conv3_w, self.conv3_b, [1, 1, 1], [1, 1, 1]))
    h = torch.cat([torch.flatten(h, 1), scales], 1)
    h = torch.relu(torch.linear(h, self.fc1_w, self.fc1_b))
    h = torch.batch_norm(h, self.bn1_w, self.bn1_b, self.bn1_mean, self.bn1_var, self.training, 0.1, 1e-5, False)
    h = torch.dropout(h, self.dropout, self.training)
    d = torch.linear(h, self.fc2_w, self.fc2_b)
    if self.descriptor_relu:
        d = torch.relu(d)
    if self.normalize_descriptor:
        d = d / torch.clamp(torch.sqrt(torch.sum(d * d, [1], True)), 1e-6)
    return d

def describe(self, x: Tensor, scales: Tensor) -> Tensor:
    return self.encode(x, scales)

def forward(self, x: Tensor, scales: Tensor) -> Tensor:
    return self.encode(x, scales)

def class_logits(self, d: Tensor) -> Tensor:
    h = torch.batch_norm(d, self.bn2_w, self.bn2_b, self.bn2_mean, self.bn2_var, self.training, 0.1, 1e-5, False)
    h = torch.dropout(h, self.classifier_dropout, self.training)
    return torch.linear(h, self.cls_w, self.cls_b)

def decode_logits(self, d: Tensor) -> Tensor:
    h = torch.relu(torch.linear(d, self.dec_fc_w, self.dec_fc_b))
    h = torch.reshape(h, [-1, self.decoder_channels, self.grid_x // 4, self.grid_y // 4, self.grid_z // 4])
    h = torch.relu(torch.conv_transpose3d(h, self.dec1_w, self.dec1_b, [2, 2, 2], [1, 1, 1], [1, 1, 1]))
    h = torch.relu(torch.conv_transpose3d(h, self.dec2_w, self.dec2_b, [2, 2, 2], [1, 1, 1], [1, 1, 1]))
    return torch.conv_transpose3d(h, self.dec3_w, self.dec3_b, [1, 1, 1], [1, 1, 1])

def reconstruct(self, d: Tensor) -> Tensor:
    return torch.sigmoid(self.decode_logits(d))

def classify(self, d: Tensor) -> Tensor:
    h = torch.relu(torch.linear(d, self.sem1_w, self.sem1_b))
    h = torch.dropout(h, self.semantic_dropout, self.training)
    return torch.linear(h, self.sem2_w, self.sem2_b)
)JIT";

at::Tensor xavier(std::vector<int64_t> shape, int64_t fan_in, int64_t fan_out) {
  const double bound = std::sqrt(6.0 / static_cast<double>(fan_in + fan_out));
  return (at::rand(shape) * 2.0 - 1.0) * bound;
}

}  // namespace

torch::jit::Module build_model(const TrainConfig& cfg, int num_classes) {
  const auto& p = cfg.preprocessing;
  const auto& mc = cfg.model;
  description::check_preprocessing(p);
  at::manual_seed(cfg.seed);
  torch::jit::Module m("SegmapDescriptor");
  m.register_attribute("training", c10::BoolType::get(), true);
  m.register_attribute("format", c10::StringType::get(), std::string("segmap-cnn-1"));
  m.register_attribute("architecture", c10::StringType::get(), mc.architecture);
  m.register_attribute("grid_x", c10::IntType::get(), int64_t{p.grid_x});
  m.register_attribute("grid_y", c10::IntType::get(), int64_t{p.grid_y});
  m.register_attribute("grid_z", c10::IntType::get(), int64_t{p.grid_z});
  m.register_attribute("min_voxel_m", c10::FloatType::get(), p.min_voxel_m);
  m.register_attribute("align", c10::BoolType::get(), p.align);
  m.register_attribute("descriptor_size", c10::IntType::get(), int64_t{mc.descriptor_size});
  m.register_attribute("num_classes", c10::IntType::get(), int64_t{num_classes});
  m.register_attribute("decoder_channels", c10::IntType::get(), int64_t{mc.decoder_channels});
  m.register_attribute("dropout", c10::FloatType::get(), mc.dropout);
  m.register_attribute("classifier_dropout", c10::FloatType::get(), mc.classifier_dropout);
  m.register_attribute("semantic_dropout", c10::FloatType::get(), mc.semantic_dropout);
  m.register_attribute("decoder_trained", c10::BoolType::get(), cfg.loss.reconstruction_weight > 0);
  m.register_attribute("semantic_trained", c10::BoolType::get(), false);
  m.register_attribute("descriptor_relu", c10::BoolType::get(), mc.descriptor_relu);
  m.register_attribute("normalize_descriptor", c10::BoolType::get(), mc.normalize_descriptor);

  auto param = [&](const std::string& name, at::Tensor t) {
    m.register_parameter(name, t.contiguous().set_requires_grad(true), false);
  };
  auto buffer = [&](const std::string& name, at::Tensor t) { m.register_buffer(name, t); };
  auto conv = [&](const std::string& name, int64_t in, int64_t out) {
    param(name + "_w", xavier({out, in, 3, 3, 3}, in * 27, out * 27));
    param(name + "_b", at::zeros({out}));
  };
  auto deconv = [&](const std::string& name, int64_t in, int64_t out) {
    param(name + "_w", xavier({in, out, 3, 3, 3}, out * 27, in * 27));
    param(name + "_b", at::zeros({out}));
  };
  auto linear = [&](const std::string& name, int64_t in, int64_t out) {
    param(name + "_w", xavier({out, in}, in, out));
    param(name + "_b", at::zeros({out}));
  };
  auto bn = [&](const std::string& name, int64_t n) {
    param(name + "_w", at::ones({n}));
    param(name + "_b", at::zeros({n}));
    buffer(name + "_mean", at::zeros({n}));
    buffer(name + "_var", at::ones({n}));
  };
  const int64_t quarter_cells = int64_t{p.grid_x / 4} * (p.grid_y / 4) * (p.grid_z / 4);
  conv("conv1", 1, mc.conv1_filters);
  conv("conv2", mc.conv1_filters, mc.conv2_filters);
  conv("conv3", mc.conv2_filters, mc.conv3_filters);
  linear("fc1", mc.conv3_filters * quarter_cells + 3, mc.fc_size);
  bn("bn1", mc.fc_size);
  linear("fc2", mc.fc_size, mc.descriptor_size);
  bn("bn2", mc.descriptor_size);
  linear("cls", mc.descriptor_size, std::max(1, num_classes));
  linear("dec_fc", mc.descriptor_size, mc.decoder_channels * quarter_cells);
  deconv("dec1", mc.decoder_channels, mc.decoder_channels);
  deconv("dec2", mc.decoder_channels, mc.decoder_channels);
  deconv("dec3", mc.decoder_channels, 1);
  linear("sem1", mc.descriptor_size, mc.semantic_hidden);
  linear("sem2", mc.semantic_hidden, 3);
  m.define(kSource);
  return m;
}

std::vector<at::Tensor> descriptor_parameters(const torch::jit::Module& m) {
  std::vector<at::Tensor> out;
  for (const auto& p : m.named_parameters(false))
    if (p.name.rfind("sem", 0) != 0) out.push_back(p.value);
  return out;
}

std::vector<at::Tensor> semantic_parameters(const torch::jit::Module& m) {
  std::vector<at::Tensor> out;
  for (const auto& p : m.named_parameters(false))
    if (p.name.rfind("sem", 0) == 0) out.push_back(p.value);
  return out;
}

void copy_weights(const torch::jit::Module& from, torch::jit::Module& to, const std::string& from_name) {
  at::NoGradGuard no_grad;
  // The descriptor layer's form is code, not weights: the same weights give another descriptor under another
  // form. Models written before these attributes existed had a ReLU and no normalization.
  for (const auto& [key, before] : {std::pair<const char*, bool>{"descriptor_relu", true},
                                    std::pair<const char*, bool>{"normalize_descriptor", false}}) {
    const bool was = from.hasattr(key) ? from.attr(key).toBool() : before;
    const bool is = to.attr(key).toBool();
    if (was != is)
      throw InputError(from_name + ": trained with model." + key + " = " + (was ? "true" : "false") +
                       ", the configured network has " + (is ? "true" : "false") + ": set model." + key + ": " +
                       (was ? "true" : "false") + " to use this model");
  }
  auto copy_all = [&](auto src_list, auto dst_list, const char* what) {
    std::map<std::string, at::Tensor> src;
    for (const auto& s : src_list) src[s.name] = s.value;
    for (const auto& d : dst_list) {
      auto it = src.find(d.name);
      if (it == src.end() || !it->second.sizes().equals(d.value.sizes()))
        throw InputError(from_name + ": " + what + " '" + d.name +
                         "' is missing or has another shape than the configured network (check model.* and "
                         "preprocessing.* against the model's training config)");
      d.value.copy_(it->second);
    }
  };
  copy_all(from.named_parameters(false), to.named_parameters(false), "parameter");
  copy_all(from.named_buffers(false), to.named_buffers(false), "buffer");
  if (from.hasattr("semantic_trained")) to.setattr("semantic_trained", from.attr("semantic_trained"));
  if (from.hasattr("decoder_trained")) to.setattr("decoder_trained", from.attr("decoder_trained"));
}

at::Tensor voxels_tensor(Batch& b, const description::PreprocessingConfig& pre) {
  return at::from_blob(b.voxels.data(),
                       {static_cast<int64_t>(b.size), 1, pre.grid_x, pre.grid_y, pre.grid_z}, at::kFloat);
}

at::Tensor scales_tensor(Batch& b) {
  return at::from_blob(b.scales.data(), {static_cast<int64_t>(b.size), 3}, at::kFloat);
}

at::Tensor encode(torch::jit::Module& m, const at::Tensor& voxels, const at::Tensor& scales) {
  return m.get_method("encode")({voxels, scales}).toTensor();
}

at::Tensor call(torch::jit::Module& m, const char* method, const at::Tensor& x) {
  return m.get_method(method)({x}).toTensor();
}

void save_module(torch::jit::Module& m, const std::filesystem::path& path) {
  const auto tmp = io::temporary_path_for(path);
  std::error_code ec;
  std::filesystem::create_directories(path.parent_path().empty() ? "." : path.parent_path(), ec);
  try {
    m.save(tmp.string());
  } catch (const c10::Error& e) {
    std::filesystem::remove(tmp, ec);
    const std::string why = io::write_failure_hint(path);
    throw OutputError(path.string() + ": cannot write the model: " + (why.empty() ? "" : why + ": ") +
                      e.what_without_backtrace());
  }
  io::rename_into_place(tmp, path, "temporary model file");
}

torch::jit::Module load_module(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) throw InputError(path.string() + ": model file not found");
  torch::jit::Module m;
  try {
    m = torch::jit::load(path.string());
  } catch (const c10::Error& e) {
    throw InputError(path.string() + ": not a readable TorchScript model (corrupt or truncated file?): " +
                     e.what_without_backtrace());
  }
  if (!m.hasattr("format") || m.attr("format").toStringRef() != "segmap-cnn-1")
    throw InputError(path.string() + ": a TorchScript file, but not a segmap descriptor model (no format "
                     "attribute 'segmap-cnn-1')");
  return m;
}

}  // namespace segmap::trainer
