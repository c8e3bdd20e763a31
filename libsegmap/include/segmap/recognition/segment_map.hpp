#pragma once
// The target map of segment recognition: one entry per complete segment with its
// centroid, descriptor and (optionally) semantic class.
//
// A new segment whose centroid lies within `duplicate_distance_m` of existing entries
// replaces them when it is at least as large as each of them (the newer, more complete
// observation; the original used 2.0-2.5 m); otherwise it is dropped. Segments are
// re-created in pieces when an object straddles the local map's edge, and those pieces
// must not evict the complete segment. Replaced entries are masked at once and the storage is compacted when
// they outnumber the live ones, so memory stays bounded on long runs. Entries are named
// by a stable `id`; their storage index changes on compaction.
//
// Descriptors live in an ApproximateIndex (`map.index.*`, approximate_index.hpp) whose ids are the
// map's slots: exact (DescriptorIndex, float or int8) by default; with `index.type: faiss-ivf` a FAISS
// IVF-SQ8 index once `index.exact_below` entries are live, which is then the only descriptor store
// (descriptor() decodes its codes). Replacing masks the slot in the index (O(1)); compaction copies
// the live entries' codes into a fresh index with the same lists.

#include <cstdint>
#include <functional>
#include <vector>

#include <Eigen/Core>

#include "segmap/common/types.hpp"
#include "segmap/recognition/approximate_index.hpp"
#include "segmap/recognition/centroid_index.hpp"
#include "segmap/recognition/descriptor_index.hpp"

namespace segmap::recognition {

struct SegmentMapConfig {
  double duplicate_distance_m = 2.0;
  double duplicate_time_window_s = 0.0;
  bool keep_points = false;
  /// Descriptor storage (float or int8): keys `descriptor_storage`, `int8_*` of this section.
  DescriptorIndexConfig descriptors = {};
  /// Retrieval index (`index.type: exact | auto | faiss-ivf`, ...): the section `index`.
  ApproximateIndexConfig index = {};

  template <class V>
  void visit(V& v) {
    v.field("duplicate_distance_m", duplicate_distance_m,
            "A new segment replaces map segments whose centroids lie within this distance [m] "
            "(0: keep every segment).",
            {0.0, 100.0});
    v.field("duplicate_time_window_s", duplicate_time_window_s,
            "Only segments observed within this time of the new one count as duplicates, so that a later "
            "pass over a place keeps the earlier pass's segments (0: any time).",
            {0.0, 1e12});
    v.field("keep_points", keep_points,
            "Keep the points of map segments in memory (needed for ICP refinement; not saved).");
    descriptors.visit(v);
    v.section("index", index,
              "Retrieval index of the map's descriptors: exact by default; faiss-ivf keeps the map in a "
              "FAISS IVF-SQ8 index once it has exact_below live segments (docs/localization.md, \"Approximate "
              "index for large maps\").");
  }
};

/// A segment as it enters the map (insert, from_entries).
struct MapSegment {
  std::uint64_t id = 0;           ///< segment (track) id, unique in the map
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  std::uint64_t frame = 0;        ///< frame of the observation that was described (below 2^32)
  double time = 0.0;              ///< its time [s]
  std::int16_t semantic_class = -1;  ///< -1: unknown
  std::uint16_t source = 0;       ///< robot / drive that observed it
  std::uint32_t num_points = 0;   ///< points of the raw segment (for the size report)
  std::vector<Eigen::Vector3f> points;  ///< kept only with keep_points (SegmentMap::points)
  /// Frames of the track's observations s_1..s_n: kept with keep_points (SegmentMap::observed_frames; in
  /// memory only, not in map files; the viewer shows them).
  std::vector<std::uint64_t> observed_frames;
};

/// A map segment as the map holds it (SegmentMap::entry), without its points (SegmentMap::points).
/// The map stores these fields column by column in 28 bytes a segment, the centroid in float
/// (12 bytes, in its centroid index).
struct MapEntry {
  std::uint64_t id = 0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();  ///< float precision
  std::uint64_t frame = 0;
  double time = 0.0;
  std::int16_t semantic_class = -1;
  std::uint16_t source = 0;
  std::uint32_t num_points = 0;
};

/// Size of a map against its raw segment points (12 bytes a point, as in the paper).
struct MapSizeReport {
  std::size_t segments = 0;
  std::size_t raw_point_bytes = 0;
  std::size_t descriptor_bytes = 0;  ///< descriptors as stored (4 or 1 bytes a value) + 36 bytes of metadata each (paper: 288 bits)
  std::size_t index_bytes = 0;       ///< the descriptor store and index in memory (ApproximateIndex::memory_bytes())
  double compression() const { return descriptor_bytes ? double(raw_point_bytes) / double(descriptor_bytes) : 0.0; }
};

class SegmentMap {
 public:
  explicit SegmentMap(int descriptor_dim = 0, SegmentMapConfig config = {});

  int descriptor_dim() const { return index_.dim(); }
  const SegmentMapConfig& config() const { return config_; }
  /// The rules for later inserts (a loaded map's duplicate rule, keep_points for new segments).
  /// The descriptor storage and the index stay as the map was created.
  void set_config(const SegmentMapConfig& config) {
    const DescriptorIndexConfig storage = config_.descriptors;
    const ApproximateIndexConfig index = config_.index;
    config_ = config;
    config_.descriptors = storage;
    config_.index = index;
  }
  /// Live entries.
  std::size_t size() const { return live_; }
  /// Storage slots (live + replaced, until compaction). Indices run over [0, slots()).
  std::size_t slots() const { return ids_.size(); }
  bool alive(std::uint32_t index) const { return alive_[index] != 0; }
  /// Entry `index` (a copy assembled from the map's columns).
  MapEntry entry(std::uint32_t index) const;
  /// Single fields of entry `index`, for loops over every slot.
  std::uint64_t id(std::uint32_t index) const { return ids_[index]; }
  double time(std::uint32_t index) const { return times_[index]; }
  std::uint16_t source(std::uint32_t index) const { return sources_[index]; }
  Eigen::Vector3d centroid(std::uint32_t index) const { return centroids_.point(index); }
  /// Points of entry `index` (empty unless keep_points was on when it was inserted; replaced
  /// entries' points are released).
  const std::vector<Eigen::Vector3f>& points(std::uint32_t index) const;
  /// Observation frames of entry `index` (kept like its points: with keep_points).
  const std::vector<std::uint64_t>& observed_frames(std::uint32_t index) const;
  /// Entry `index` with a copy of its points and observation frames, ready to insert into another map.
  MapSegment segment(std::uint32_t index) const;
  /// Descriptor of entry `index` (int8 storage: decoded; FAISS: its SQ8 code decoded).
  Eigen::VectorXf descriptor(std::uint32_t index) const { return index_.descriptor(index); }
  const std::vector<std::uint8_t>& alive_mask() const { return alive_; }
  /// The exact descriptor store (float or int8), slot for slot; empty once index().approximate().
  const DescriptorIndex& descriptors() const { return index_.exact(); }
  /// The descriptor store and retrieval index (ids = slots).
  const ApproximateIndex& index() const { return index_; }

  struct InsertResult {
    bool inserted = false;
    std::size_t replaced = 0;
  };
  /// Inserts a segment, replacing smaller duplicates (or is dropped for a larger one).
  /// The first insert into an empty map of dimension 0 fixes the dimension.
  InsertResult insert(MapSegment segment, const Eigen::Ref<const Eigen::VectorXf>& descriptor);
  /// A map of `entries`, all live, entry i described by entry i of `descriptors` (no duplicate rule
  /// applied: a loaded map file). Throws InputError when the counts differ.
  /// The map's index is built from `descriptors` with config.index (faiss-ivf: trained at once when
  /// there are at least exact_below entries).
  static SegmentMap from_entries(std::vector<MapSegment> entries, DescriptorIndex descriptors, SegmentMapConfig config);
  /// The same with a ready index (entry i is its id i, none removed; a loaded FAISS index or a subset).
  static SegmentMap from_entries(std::vector<MapSegment> entries, ApproximateIndex index, SegmentMapConfig config);

  /// k nearest live entries of each query column; `allowed` further restricts (one flag per slot).
  std::vector<std::vector<Neighbor>> knn(const DescriptorMatrix& queries, std::size_t k,
                                         const std::vector<std::uint8_t>& allowed = {}) const;
  /// Slot indices of the live entries within `radius` of `p`.
  std::vector<std::uint32_t> within(const Eigen::Vector3d& p, double radius) const;

  /// Moves live entries rigidly: for each live entry for which `delta_of` returns true, centroid' =
  /// delta * centroid and its points likewise; the centroid index is rebuilt once (its ids are
  /// never reused, so moving entries one by one would grow it on every update). The online
  /// system's map update after a pose-graph correction. Returns the entries moved.
  std::size_t transform_entries(const std::function<bool(const MapEntry&, Pose& delta)>& delta_of);

  /// Drops replaced entries (indices change).
  void compact();

  MapSizeReport size_report() const;
  /// Bytes the map holds in memory: the entries' columns (28 bytes a slot) and kept points, slot flags,
  /// the centroid index's float points and flags (nanoflann's tree not counted: CentroidIndex), and the
  /// descriptor index (ApproximateIndex::memory_bytes()).
  std::size_t memory_bytes() const;

 private:
  // Records a live entry whose descriptor is `slot` of the index.
  void append(MapSegment segment, std::uint32_t slot);
  // Entry `index` as a MapSegment without its points and observation frames.
  MapSegment fields(std::uint32_t index) const;

  SegmentMapConfig config_;
  // The entries, column by column, slot for slot (28 bytes a slot).
  std::vector<std::uint64_t> ids_;
  std::vector<double> times_;
  std::vector<std::uint32_t> frames_;
  std::vector<std::uint32_t> num_points_;
  std::vector<std::int16_t> classes_;
  std::vector<std::uint16_t> sources_;
  std::vector<std::uint8_t> alive_;
  /// Points by slot (keep_points); shorter than slots() when the last entries have none.
  std::vector<std::vector<Eigen::Vector3f>> points_;
  std::vector<std::vector<std::uint64_t>> observed_;  ///< as points_
  ApproximateIndex index_;
  CentroidIndex centroids_;  ///< its ids are the slots (every slot added in order, dead ones removed)
  std::size_t live_ = 0;
};

}  // namespace segmap::recognition
