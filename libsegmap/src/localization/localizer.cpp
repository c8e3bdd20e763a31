#include "segmap/localization/localizer.hpp"
#include "segmap/common/timing.hpp"

#include <algorithm>
#include <chrono>
#include <future>
#include <unordered_set>

#include "segmap/config/fields.hpp"
#include "segmap/io/semantic_classes.hpp"

namespace segmap::localization {

namespace {
constexpr int kVehicleClass = static_cast<int>(SegmentClass::kVehicle);  // what classify() returns for vehicles
}  // namespace

Localizer::Localizer(const LocalizerConfig& config, const segmentation::SegmentationPipelineConfig& segmentation,
                     description::SegmentDescriber& describer, std::uint16_t source, bool keep_points)
    : config_(config), pipeline_(segmentation), describer_(&describer), source_(source), keep_points_(keep_points) {
  config::validate(config_);
}

Localizer::~Localizer() {
  if (worker_.valid()) worker_.wait();  // its exception, if any, dies with it
}

std::string VerificationStats::yaml() const {
  return "verification:\n  clique_searches: " + std::to_string(searches) +
         "\n  clique_budget_hits: " + std::to_string(budget_hits) +
         "\n  clique_max_nodes: " + std::to_string(max_nodes) + "\n";
}

void Localizer::add_completed(DescriptionJob& job, const std::vector<segmentation::Track>& tracks) {
  for (const auto& t : tracks) {
    if (t.end == segmentation::TrackEnd::kMerged || t.observations.empty()) {
      local_.erase(t.id);
      continue;
    }
    LocalSegment fin;
    const auto it = local_.find(t.id);
    if (it != local_.end() && !it->second.points.empty()) {
      fin = std::move(it->second);
    } else {  // never seen as a snapshot: fall back to the last observation
      const segmentation::Observation& o = t.observations.back();
      fin.centroid = o.centroid;
      fin.points = o.points;
      fin.labels = o.labels;
      fin.frame = o.frame;
      fin.time = o.time;
    }
    if (it != local_.end()) local_.erase(it);
    DescribedSegment s;
    s.segment.id = map_id(t.id);
    s.segment.centroid = fin.centroid;
    s.segment.frame = fin.frame;
    s.segment.time = fin.time;
    s.segment.source = source_;
    s.segment.num_points = static_cast<std::uint32_t>(fin.points.size());
    for (const auto& o : t.observations) s.segment.observed_frames.push_back(o.frame);
    job.completed.push_back(std::move(s));
    job.finals.push_back(std::move(fin));
  }
}

// Touches only the job and the (thread-safe) describer: it may run on the worker.
void Localizer::run_job(DescriptionJob& job) {
  const auto t0 = Clock::now();
  std::vector<const std::vector<Eigen::Vector3f>*> pts;
  if (!job.finals.empty()) {
    for (const auto& f : job.finals) pts.push_back(&f.points);
    job.d_final = describer_->describe(pts);
    job.cls_final = describer_->classify(job.d_final);
  }
  if (!job.points.empty()) {
    pts.clear();
    for (const auto& p : job.points) pts.push_back(&p);
    job.d_snap = describer_->describe(pts);
    job.cls_snap = describer_->classify(job.d_snap);
  }
  job.ms = ms_since(t0);
}

void Localizer::apply(DescriptionJob& job) {
  timings_.description_worker_ms += job.ms;
  timings_.described_segments += job.finals.size() + job.points.size();
  for (const auto& f : job.finals) timings_.described_points += f.points.size();
  for (const auto& p : job.points) timings_.described_points += p.size();
  for (std::size_t i = 0; i < job.completed.size(); ++i) {
    DescribedSegment& out = job.completed[i];
    out.segment.semantic_class = static_cast<std::int16_t>(job.cls_final[i]);
    if (config_.reject_vehicles && job.cls_final[i] == kVehicleClass) {
      ++rejected_vehicles_;
      continue;
    }
    out.descriptor = job.d_final.col(static_cast<Eigen::Index>(i));
    if (keep_points_) out.segment.points = std::move(job.finals[i].points);
    completed_.push_back(std::move(out));
  }
  for (std::size_t c = 0; c < job.ids.size(); ++c) {
    const auto it = local_.find(job.ids[c]);
    if (it == local_.end()) continue;  // completed or merged since the batch was made
    it->second.described_size = job.points[c].size();
    it->second.descriptor = job.d_snap.col(static_cast<Eigen::Index>(c));
    it->second.semantic_class = job.cls_snap[c];
  }
}

void Localizer::collect() {
  if (!worker_.valid()) return;
  worker_.get();  // rethrows the worker's exception
  std::unique_ptr<DescriptionJob> job = std::move(pending_);
  apply(*job);
}

const segmentation::ScanResult& Localizer::process(const PointCloud& points, const std::vector<PointLabel>& labels,
                                                   const Pose& T_odom_sensor, double time, std::size_t frame) {
  timings_ = {};
  ++scans_;
  auto t0 = Clock::now();
  const segmentation::ScanResult& r = pipeline_.process(points, labels, T_odom_sensor, time, frame);
  std::vector<segmentation::SegmentSnapshot> snaps = pipeline_.segments();
  timings_.segmentation_ms = ms_since(t0);

  t0 = Clock::now();
  collect();  // the previous scan's batch (worker), before deciding what to describe now
  auto job = std::make_unique<DescriptionJob>();
  add_completed(*job, r.completed);

  std::unordered_set<std::uint32_t> present;
  for (auto& s : snaps) {
    present.insert(s.id);
    LocalSegment& l = local_[s.id];
    l.centroid = s.centroid;
    l.frame = frame;
    l.time = time;
    const double grown = static_cast<double>(l.described_size) * (1.0 + config_.describe_growth);
    if (l.described_size == 0 || static_cast<double>(s.points.size()) >= grown) {
      job->ids.push_back(s.id);
      job->points.push_back(s.points);
    }
    l.points = std::move(s.points);
    l.labels = std::move(s.labels);
  }
  for (auto it = local_.begin(); it != local_.end();)
    it = present.count(it->first) ? std::next(it) : local_.erase(it);
  if (!job->ids.empty() || !job->finals.empty()) {
    if (config_.describe_on_worker) {
      pending_ = std::move(job);
      DescriptionJob* j = pending_.get();
      worker_ = std::async(std::launch::async, [this, j] { run_job(*j); });
    } else {
      run_job(*job);
      apply(*job);
    }
  }
  timings_.description_ms = ms_since(t0);
  return r;
}

LocalizationResult Localizer::localize(const recognition::SegmentMap& map, double query_time, bool time_filter,
                                       bool own_source_only) {
  LocalizationResult out;
  out.local_segments = local_.size();
  if ((scans_ - 1) % static_cast<std::size_t>(config_.localize_every_n_scans) != 0) return out;
  if (local_.size() < static_cast<std::size_t>(config_.min_local_segments) || map.size() == 0) return out;
  if (map.descriptor_dim() != describer_->dim())
    throw InputError("segment map descriptors have " + std::to_string(map.descriptor_dim()) +
                     " values but the '" + describer_->name() + "' describer gives " +
                     std::to_string(describer_->dim()) + ": build the map with the same descriptor");
  out.attempted = true;

  auto t0 = Clock::now();
  std::vector<std::uint32_t> ids;
  ids.reserve(local_.size());
  for (const auto& kv : local_)  // not yet described (worker): not a query before its batch is in
    if (kv.second.described_size > 0 && !(config_.reject_vehicles && kv.second.semantic_class == kVehicleClass))
      ids.push_back(kv.first);
  if (ids.size() < static_cast<std::size_t>(config_.min_local_segments)) {
    out.attempted = false;
    return out;
  }
  std::sort(ids.begin(), ids.end());
  DescriptorMatrix q(describer_->dim(), static_cast<Eigen::Index>(ids.size()));
  recognition::Point3List local_c;
  for (std::size_t i = 0; i < ids.size(); ++i) {
    const LocalSegment& l = local_.at(ids[i]);
    q.col(static_cast<Eigen::Index>(i)) = l.descriptor;
    local_c.push_back(l.centroid);
  }
  std::vector<std::uint8_t> allowed;
  if (time_filter) {
    allowed.resize(map.slots());
    const double latest = query_time - config_.time_filter_s;
    for (std::uint32_t s = 0; s < map.slots(); ++s) {
      allowed[s] = (map.time(s) <= latest || (own_source_only && map.source(s) != source_)) ? 1 : 0;
    }
  }
  const auto nn = map.knn(q, static_cast<std::size_t>(config_.knn), allowed);
  if (record_retrieval_) {
    out.retrieved.resize(nn.size());
    for (std::size_t l = 0; l < nn.size(); ++l) {
      out.retrieved[l].centroid = local_c[l];
      for (const auto& n : nn[l]) out.retrieved[l].map_slots.push_back(n.index);
    }
  }
  // Map slots -> compact indices for the verifier.
  std::unordered_map<std::uint32_t, std::uint32_t> compact;
  recognition::Point3List map_c;
  std::vector<std::uint32_t> slot_of;
  std::vector<recognition::Candidate> cands;
  for (std::size_t l = 0; l < nn.size(); ++l)
    for (const auto& n : nn[l]) {
      auto [it, inserted] = compact.emplace(n.index, static_cast<std::uint32_t>(map_c.size()));
      if (inserted) {
        map_c.push_back(map.centroid(n.index));
        slot_of.push_back(n.index);
      }
      cands.push_back({static_cast<std::uint32_t>(l), it->second, n.distance});
    }
  timings_.retrieval_ms = ms_since(t0);

  t0 = Clock::now();
  const recognition::Verification v = recognition::verify_candidates(local_c, map_c, std::move(cands), config_.verification);
  timings_.verification_ms = ms_since(t0);
  if (v.candidates >= static_cast<std::size_t>(config_.verification.min_consistent))  // the clique search ran
    verification_stats_ += VerificationStats{1, v.clique_complete ? 0u : 1u, v.clique_nodes};
  out.candidates = v.candidates;
  out.edges = v.edges;
  out.inliers = v.inliers.size();
  out.clique_size = v.clique_size;
  out.rms_m = v.rms_m;
  if (!v.accepted) return out;
  out.accepted = true;
  out.T_map_local = v.T_map_local;
  std::vector<std::uint64_t> frames;
  for (const auto& c : v.inliers) {
    const recognition::MapEntry m = map.entry(slot_of[c.map]);
    out.matches.emplace_back(map_id(ids[c.local]), m.id);
    frames.push_back(m.frame);
  }
  std::nth_element(frames.begin(), frames.begin() + static_cast<std::ptrdiff_t>(frames.size() / 2), frames.end());
  out.map_anchor_frame = frames[frames.size() / 2];

  if (config_.icp.enabled && keep_points_) {
    t0 = Clock::now();
    std::vector<Eigen::Vector3f> src, dst;
    for (const auto& c : v.inliers) {
      const auto& lp = local_.at(ids[c.local]).points;
      src.insert(src.end(), lp.begin(), lp.end());
      const auto& mp = map.points(slot_of[c.map]);
      dst.insert(dst.end(), mp.begin(), mp.end());
    }
    if (!src.empty() && !dst.empty()) {
      const recognition::IcpResult r = recognition::icp_point_to_point(src, dst, out.T_map_local, config_.icp);
      if (r.inliers >= src.size() / 2) {
        out.T_map_local = r.T;
        out.icp_refined = true;
      }
    }
    timings_.icp_ms = ms_since(t0);
  }
  return out;
}

std::vector<DescribedSegment> Localizer::take_completed() {
  std::vector<DescribedSegment> out;
  out.swap(completed_);
  return out;
}

void Localizer::flush() {
  collect();
  DescriptionJob job;
  add_completed(job, pipeline_.flush());
  run_job(job);
  apply(job);
  local_.clear();
}

}  // namespace segmap::localization
