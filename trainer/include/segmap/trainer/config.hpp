#pragma once
// Configuration of segmap-train: one struct per concern, defaults as member initialisers
// (the paper's values), every field listed once in `visit` (see segmap/config/fields.hpp).

#include <cstdint>
#include <string>

#include "segmap/description/preprocessing.hpp"

namespace segmap::trainer {

/// Sizes of the descriptor CNN. The defaults are SegMap; SegMini halves filters and dense sizes.
struct ModelConfig {
  std::string architecture = "segmap";  ///< a name stored in the exported model
  int conv1_filters = 32;
  int conv2_filters = 64;
  int conv3_filters = 64;
  int fc_size = 512;
  int descriptor_size = 64;
  int decoder_channels = 32;  ///< channels of the decoder's 1/4-resolution volume
  double dropout = 0.5;
  double classifier_dropout = 0.35;
  int semantic_hidden = 64;
  double semantic_dropout = 0.5;
  bool descriptor_relu = false;       ///< ReLU on the descriptor layer (the original SegMap's; off: linear)
  bool normalize_descriptor = false;  ///< the descriptor scaled to unit length, before every head

  template <class V>
  void visit(V& v) {
    v.choice("architecture", architecture, {"segmap", "segmini", "custom"},
             "Name of the architecture (sizes below), stored in the exported model.");
    v.field("conv1_filters", conv1_filters, "Filters of the first 3x3x3 convolution.", {1, 1024});
    v.field("conv2_filters", conv2_filters, "Filters of the second convolution.", {1, 1024});
    v.field("conv3_filters", conv3_filters, "Filters of the third convolution.", {1, 1024});
    v.field("fc_size", fc_size, "Width of the first fully connected layer.", {1, 65536});
    v.field("descriptor_size", descriptor_size, "Descriptor dimension (paper: 64).", {2, 4096});
    v.field("decoder_channels", decoder_channels,
            "Channels of the decoder volume at 1/4 resolution (its FC has channels*cells/64 outputs).", {1, 1024});
    v.field("dropout", dropout, "Dropout after the first FC layer.", {0.0, 0.95});
    v.field("classifier_dropout", classifier_dropout, "Dropout before the classification layer.", {0.0, 0.95});
    v.field("semantic_hidden", semantic_hidden, "Hidden width of the semantic head.", {1, 4096});
    v.field("semantic_dropout", semantic_dropout, "Dropout of the semantic head.", {0.0, 0.95});
    v.field("descriptor_relu", descriptor_relu,
            "ReLU on the descriptor layer, as the original SegMap (segmap-paper.yaml); false: a linear descriptor, "
            "without the all-zero descriptors a ReLU gives some segments (indistinguishable from each other) and "
            "with every dimension used by every segment: better on the simulated test drive and on real scan "
            "pairs (docs/evaluation.md, \"Levers\").");
    v.field("normalize_descriptor", normalize_descriptor,
            "Scale the descriptor to unit length inside the model, before the losses and the heads: retrieval "
            "by direction only. The exported model's describe() returns the unit vector.");
  }
};

/// L = classification_weight * Lc + reconstruction_weight * Lr + triplet_weight * Lt.
struct LossConfig {
  double classification_weight = 1.0;
  double reconstruction_weight = 200.0;  ///< the paper's alpha
  double bce_gamma = 0.9;                ///< weight of occupied voxels in the weighted BCE
  double triplet_weight = 0.0;
  double triplet_margin = 0.5;
  int triplet_memory = 0;                ///< cross-batch memory of the triplet term (0: the batch only)
  double label_smoothing = 0.0;          ///< 0: the paper's plain cross entropy
  double reconstruction_fraction = 1.0;  ///< share of each training batch that is decoded (spread over it)

  template <class V>
  void visit(V& v) {
    v.field("classification_weight", classification_weight, "Weight of the softmax cross entropy.", {0.0, 1e6});
    v.field("reconstruction_weight", reconstruction_weight,
            "alpha: weight of the weighted binary cross entropy of the decoder (0 disables the decoder).", {0.0, 1e6});
    v.field("bce_gamma", bce_gamma, "gamma: weight of occupied voxels in the reconstruction loss.", {0.0, 1.0});
    v.field("triplet_weight", triplet_weight, "Weight of the batch-hard triplet loss (Hermans et al. 2017).", {0.0, 1e6});
    v.field("triplet_margin", triplet_margin, "Margin of the triplet loss (descriptor units).", {0.0, 1e6});
    v.field("triplet_memory", triplet_memory,
            "Cross-batch memory (Wang et al. 2020): the descriptors (without gradient) and classes of up to this "
            "many of the latest training samples are extra positives and negatives of the batch-hard triplet term, "
            "more and harder negatives at almost no cost. Cleared at the start of each epoch (so --resume, which "
            "resumes at an epoch, gives the same weights); per process in a distributed run. 0: the batch only.",
            {0, 1000000});
    v.field("label_smoothing", label_smoothing,
            "Label smoothing of the cross entropy: the target puts this much probability uniformly on all classes.",
            {0.0, 0.99});
    v.field("reconstruction_fraction", reconstruction_fraction,
            "Training steps decode (and compute the reconstruction loss of) only ceil(this x batch) samples of "
            "each batch, spread evenly over it: the decoder costs more than the encoder. Validation decodes all.",
            {0.01, 1.0});
  }
};

/// Applied to every training sample at every epoch, before voxelization. The sensor effects (jitter,
/// resampling, scan lines, holes, ground remnants; trainer/augmentation.hpp) are off by default and run before
/// removal, occlusion and rotation, each from its own seeded stream.
struct AugmentationConfig {
  bool enabled = true;
  bool rotate = true;                   ///< random rotation about z
  double max_removed_fraction = 0.1;    ///< random removal of U[0, this] of the points
  double max_occluded_fraction = 0.5;   ///< points on one side of a random plane, U[0, this]
  double flip_probability = 0.0;        ///< rotate the aligned grid by 180 degrees about z
  double jitter_sigma_m = 0.0;          ///< Gaussian noise per point and axis (0: off)
  double resample_probability = 0.0;    ///< re-voxelize at U[0.1, max_resample_voxel_m] (0: off)
  double max_resample_voxel_m = 0.3;
  double scanline_probability = 0.0;    ///< keep only the rings of a virtual LiDAR (0: off)
  double min_scanline_spacing_deg = 0.33;
  double max_scanline_spacing_deg = 0.5;
  double min_scanline_range_m = 5.0;
  double max_scanline_range_m = 40.0;
  int max_holes = 0;                    ///< remove the points in up to this many vertical cylinders (0: off)
  double max_hole_radius_m = 0.5;
  double ground_remnant_probability = 0.0;  ///< add a ground patch at the segment's bottom (0: off)
  double visibility_probability = 0.0;  ///< keep only what a virtual sensor sees of the segment (0: off)
  double min_view_range_m = 5.0;
  double max_view_range_m = 30.0;

  template <class V>
  void visit(V& v) {
    v.field("enabled", enabled, "Augment training samples (validation samples never are).");
    v.field("rotate", rotate, "Random rotation about z.");
    v.field("max_removed_fraction", max_removed_fraction, "Remove a random U[0, this] fraction of the points.", {0.0, 0.9});
    v.field("max_occluded_fraction", max_occluded_fraction,
            "Remove the points on one side of a random vertical plane, a U[0, this] fraction (the paper: at most "
            "half; more imitates the small early observations of a growing segment).", {0.0, 0.9});
    v.field("flip_probability", flip_probability,
            "Rotate the aligned, voxelized segment by 180 degrees about the vertical axis with this probability: "
            "the alignment's flip rule decides by where the points are, and a segment seen from the other side "
            "of the street can come out flipped; this teaches the descriptor not to depend on it.",
            {0.0, 1.0});
    v.field("jitter_sigma_m", jitter_sigma_m,
            "Sensor effects (this and the keys below; all off by default, applied in the order ground remnant, "
            "holes, scan lines, resampling, jitter, before the removal, occlusion and rotation above). "
            "Jitter: add Gaussian noise of this standard deviation [m] to every coordinate of every point "
            "(range noise, mixed points at depth edges). 0: off.",
            {0.0, 0.2});
    v.field("resample_probability", resample_probability,
            "With this probability re-voxelize the segment at a voxel side U[0.1, max_resample_voxel_m] on a "
            "randomly shifted grid, one point per occupied voxel at the centroid of its points: the sparser look "
            "of a segment seen from afar or in few scans. 0: off.",
            {0.0, 1.0});
    v.field("max_resample_voxel_m", max_resample_voxel_m, "Largest voxel side of the resampling [m].", {0.1, 1.0});
    v.field("scanline_probability", scanline_probability,
            "With this probability keep only the points on the rings of a virtual spinning LiDAR: a sensor "
            "U[min_scanline_range_m, max_scanline_range_m] away horizontally from the segment's centroid in a "
            "random direction, 1.73 m above its lowest point, with beams every U[min_scanline_spacing_deg, "
            "max_scanline_spacing_deg] degrees of elevation at a random phase; a point is kept when a beam's cone "
            "crosses the height of its 0.1 m map cell at the point's horizontal distance from the sensor (one "
            "voxel per beam on a vertical surface; surfaces nearly parallel to a beam keep a wider band, as "
            "nothing along the beam occludes). If no point is on a ring the segment is left "
            "as it is. 0: off.",
            {0.0, 1.0});
    v.field("min_scanline_spacing_deg", min_scanline_spacing_deg,
            "Smallest elevation step between the virtual LiDAR's beams [deg] (the HDL-64E: 1/3 in its upper "
            "block, 1/2 in its lower one).", {0.05, 10.0});
    v.field("max_scanline_spacing_deg", max_scanline_spacing_deg,
            "Largest elevation step between the beams [deg] (at least min_scanline_spacing_deg).", {0.05, 10.0});
    v.field("min_scanline_range_m", min_scanline_range_m,
            "Smallest horizontal distance of the virtual LiDAR from the segment's centroid [m]; rings are more "
            "than a voxel apart only beyond about 0.1 m / spacing (17 m at 1/3 degree).", {1.0, 200.0});
    v.field("max_scanline_range_m", max_scanline_range_m,
            "Largest horizontal distance of the virtual LiDAR [m] (at least min_scanline_range_m).", {1.0, 200.0});
    v.field("max_holes", max_holes,
            "Remove the points inside U{0, ..., this} vertical cylinders, each centred on a random point of the "
            "segment with a radius U[0.1, max_hole_radius_m] (occlusion by poles, pedestrians, parked cars in "
            "front). Holes that would remove every point are not cut. 0: off.",
            {0, 16});
    v.field("max_hole_radius_m", max_hole_radius_m, "Largest radius of a hole [m].", {0.1, 5.0});
    v.field("ground_remnant_probability", ground_remnant_probability,
            "With this probability add a patch of ground points next to the segment's bottom, as ground removal "
            "leaves ground attached to objects: one point per free cell of the 0.1 m map lattice at the height of "
            "the lowest point (+-0.02 m, and +-0.025 m horizontally), reaching U[0.3, 1.5] m beyond the footprint "
            "(the points within 0.3 m of the lowest) on the side facing a random horizontal direction. 0: off.",
            {0.0, 1.0});
    v.field("visibility_probability", visibility_probability,
            "With this probability keep only the points a virtual sensor sees (applied first of the sensor "
            "effects): a sensor U[min_view_range_m, max_view_range_m] away horizontally from the centroid in a "
            "random direction, 1.73 m above the lowest point; per direction bin (about 1.5 map voxels wide at "
            "the segment's distance) the points within 0.2 m of the nearest one stay. The observations of a "
            "track grow by accumulation, each holding the last; this gives the views of one scan from "
            "anywhere, which overlap only in part, as the segments of two single scans do. 0: off.",
            {0.0, 1.0});
    v.field("min_view_range_m", min_view_range_m, "Smallest horizontal distance of the virtual sensor [m].",
            {1.0, 200.0});
    v.field("max_view_range_m", max_view_range_m,
            "Largest horizontal distance of the virtual sensor [m] (at least min_view_range_m).", {1.0, 200.0});
  }

  template <class R>
  void relations(R& r) const {
    r.ordered("min_scanline_spacing_deg", min_scanline_spacing_deg, "max_scanline_spacing_deg", max_scanline_spacing_deg);
    r.ordered("min_scanline_range_m", min_scanline_range_m, "max_scanline_range_m", max_scanline_range_m);
    r.ordered("min_view_range_m", min_view_range_m, "max_view_range_m", max_view_range_m);
  }
};

/// Learning rate over the global step (see schedule.hpp); the peak is TrainConfig::learning_rate.
struct LrScheduleConfig {
  std::string type = "constant";  ///< the paper: a constant 1e-4
  int warmup_steps = 0;
  double final_fraction = 0.01;  ///< cosine: learning rate of the last step / peak
  int decay_every_steps = 1000;  ///< step: decay interval
  double decay_factor = 0.5;     ///< step: factor per interval

  template <class V>
  void visit(V& v) {
    v.choice("type", type, {"constant", "cosine", "step"},
             "constant: the peak after the warm-up; cosine: half a cosine from the peak to final_fraction x peak "
             "at the run's last step (epochs x batches per epoch); step: x decay_factor every decay_every_steps.");
    v.field("warmup_steps", warmup_steps, "Linear warm-up from peak/warmup_steps to the peak (0: none).",
            {0, 100000000});
    v.field("final_fraction", final_fraction, "cosine: learning rate at the last step as a fraction of the peak.",
            {0.0, 1.0});
    v.field("decay_every_steps", decay_every_steps, "step: steps between decays.", {1, 100000000});
    v.field("decay_factor", decay_factor, "step: factor applied at each decay.", {0.0, 1.0});
  }
};

/// The semantic head (vehicle / building / other) on the frozen descriptor.
struct SemanticConfig {
  int epochs = 0;  ///< 0: no semantic head
  int batch_size = 64;
  double learning_rate = 1e-3;
  double train_fraction = 0.7;  ///< split by segment (track), not by observation
  int max_observations_per_segment = 0;  ///< 0: every observation
  int max_validation_observations = 0;   ///< 0: every observation of the validation segments

  template <class V>
  void visit(V& v) {
    v.field("epochs", epochs, "Epochs of semantic-head training after the descriptor (0: none).", {0, 100000});
    v.field("batch_size", batch_size, "Batch size of the semantic head.", {1, 65536});
    v.field("learning_rate", learning_rate, "Adam learning rate of the semantic head.", {1e-8, 1.0});
    v.field("train_fraction", train_fraction, "Fraction of segments used for training, the rest validates.", {0.05, 0.95});
    v.field("max_observations_per_segment", max_observations_per_segment,
            "Train on at most this many observations of each training segment, evenly spaced over its growth and "
            "always with the last (most complete) one; validation uses every observation. The growing observations "
            "of a track are near-duplicates, and describing all of them is most of the head's cost (0: all).",
            {0, 1000000});
    v.field("max_validation_observations", max_validation_observations,
            "Validate on at most this many observations of the validation segments, a seeded sample (0: all). "
            "The head's validation accuracy over 4000 observations has a binomial s.d. under 0.6 %, and describing "
            "every validation observation costs as much as the head's training data.",
            {0, 1000000000});
  }
};

/// Data-parallel training over several processes (docs/trainer.md, "Distributed training"). Which rank a
/// process is and where the others are is not configuration but launch state (trainer/distributed.hpp).
struct DistributedConfig {
  double timeout_s = 120.0;  ///< a collective or the rendezvous that takes longer fails, naming the rank
  double bucket_mb = 25.0;   ///< gradients are averaged in all-reduces of about this size (PyTorch DDP's default)
  bool overlap = true;       ///< all-reduce each bucket as soon as backward has produced it

  template <class V>
  void visit(V& v) {
    v.field("timeout_s", timeout_s,
            "Seconds a rank waits for the others (rendezvous, each all-reduce) before it stops with an error naming "
            "the rank that is missing or gone. Long enough for the slowest step and for validation.",
            {1.0, 86400.0});
    v.field("bucket_mb", bucket_mb,
            "Megabytes of gradients per all-reduce: larger buckets mean fewer, more efficient messages.",
            {0.01, 4096.0});
    v.field("overlap", overlap,
            "All-reduce each bucket as soon as the backward pass has produced its gradients (buckets in reverse "
            "parameter order), overlapping communication with the rest of the backward pass; false: all at once "
            "after it. The same values either way.");
  }
};

struct TrainConfig {
  description::PreprocessingConfig preprocessing;
  ModelConfig model;
  LossConfig loss;
  AugmentationConfig augmentation;
  SemanticConfig semantic;
  LrScheduleConfig lr_schedule;
  DistributedConfig distributed;
  int epochs = 30;
  int batch_size = 64;
  double learning_rate = 1e-4;
  double grad_clip_norm = 0.0;  ///< 0: no clipping (the paper)
  bool bf16_autocast = false;   ///< training forward passes in bfloat16 where LibTorch's CPU autocast allows
  std::string sampler = "shuffle";
  int samples_per_class = 4;  ///< K of the P x K batches of the "classes" sampler
  std::string class_pairing = "random";  ///< which K observations of a class the "classes" sampler takes
  int max_batches_per_epoch = 0;
  int max_val_samples = 0;  ///< validate on a fixed seeded subset of this size (0: all)
  int decoder_batch = 0;     ///< samples per decoder pass in training (0: the whole decoded part at once)
  int eval_batch_size = 64;  ///< segments per forward pass without gradients (validation, semantic descriptors)
  int threads = 2;         ///< LibTorch intra-op threads
  int loader_threads = 1;  ///< background threads for augmentation and voxelization
  int prefetch_batches = 4;
  std::uint64_t seed = 1;
  std::string init_model;  ///< start from this exported model (e.g. to train only the semantic head)

  template <class V>
  void visit(V& v) {
    v.section("preprocessing", preprocessing, "Alignment and voxelization (stored in the exported model).");
    v.section("model", model, "Network sizes.");
    v.section("loss", loss, "Loss weights.");
    v.section("augmentation", augmentation, "Training-time augmentation.");
    v.section("semantic", semantic, "Semantic head on the frozen descriptor.");
    v.section("lr_schedule", lr_schedule, "Learning-rate schedule over the global step (peak: learning_rate).");
    v.section("distributed", distributed, "Data-parallel training over several processes or machines.");
    v.field("epochs", epochs, "Descriptor training epochs (0 with init_model: semantic head only).", {0, 100000});
    v.field("batch_size", batch_size,
            "Samples per step; in a distributed run per rank (the global batch is world size x batch_size).",
            {2, 65536});
    v.field("learning_rate", learning_rate, "Adam learning rate (the peak of lr_schedule).", {1e-8, 1.0});
    v.field("grad_clip_norm", grad_clip_norm,
            "Clip the global L2 norm of the descriptor gradients to this before each step (0: no clipping).",
            {0.0, 1e9});
    v.field("bf16_autocast", bf16_autocast,
            "Run the training steps' forward passes under LibTorch's CPU autocast to bfloat16 (convolutions and "
            "linear layers; losses in float). Validation and the exported model stay float32.");
    v.choice("sampler", sampler, {"shuffle", "classes"},
             "shuffle: every training observation once per epoch; classes: batches of "
             "batch_size/samples_per_class classes with samples_per_class observations each (triplet loss).");
    v.field("samples_per_class", samples_per_class, "K of the classes sampler.", {2, 1024});
    v.choice("class_pairing", class_pairing, {"random", "across_tracks"},
             "Which samples_per_class observations of a class the classes sampler takes: random: any of its "
             "observations; across_tracks: from as many different tracks (visits) of the class as it has, so "
             "that the triplet term pairs a segment with its other visit rather than with its own growth.");
    v.field("max_batches_per_epoch", max_batches_per_epoch, "Cap on steps per epoch (0: no cap).", {0, 100000000});
    v.field("max_val_samples", max_val_samples,
            "Validate on a fixed subset of this many observations, drawn once from the seed (0: all).",
            {0, 100000000});
    v.field("decoder_batch", decoder_batch,
            "Samples per decoder pass of a training step (0: all at once); the loss does not depend on it "
            "beyond float rounding.", {0, 65536});
    v.field("eval_batch_size", eval_batch_size,
            "Segments per forward pass when no gradient is needed (validation, the semantic head's descriptors); "
            "results do not depend on it.", {1, 65536});
    v.field("threads", threads, "LibTorch threads.", {1, 256});
    v.field("loader_threads", loader_threads, "Background threads preparing batches.", {1, 64});
    v.field("prefetch_batches", prefetch_batches, "Batches prepared ahead of the network.", {1, 1024});
    v.field("seed", seed, "Seed of initialisation, shuffling, augmentation and dropout.");
    v.field("init_model", init_model, "Exported model (model.pt) to start from; empty: Xavier initialisation.");
  }
};

/// Throws ConfigError on combinations that cannot train (grid not a multiple of 4, no loss, ...).
void check_train_config(const TrainConfig& cfg);

}  // namespace segmap::trainer
