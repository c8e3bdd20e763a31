#pragma once
// A segment map from a dense point cloud (a prior map, e.g. accumulated by another SLAM system;
// segmap-localize --map-cloud), segmented with the same segmentation settings as the scans.
//
// A dense map can be kilometres wide, larger than the local map of a scan, so it is cut into
// square x-y tiles of `tile_size_m` (the tiles' grid starts at the cloud's smallest x and y). Each
// tile is segmented on its own as one virtual scan: the points of the tile and of a margin of
// `tile_margin_m` around it, seen from a virtual sensor above the tile's centre (no rotation: the
// cloud's z axis is taken as up), go through the scans' pipeline (Localizer: SegmentationPipeline
// -> ground removal, local map voxels, incremental segmentation, tracks -> description::SegmentDescriber; a
// describer that classifies rejects vehicles as for scans). The pipeline is then flushed, and a
// completed segment is kept by the tile that holds its centroid (x-y), so that an object that
// straddles a tile edge is kept once, whole, by one tile as long as it reaches at most
// `tile_margin_m` beyond the edge; the segment map's own duplicate rule (duplicate_distance_m)
// applies on insertion as for scans.
//
// The virtual sensor stands `segmentation.ground_removal.sensor_height_m` above the ground under
// the tile's centre, estimated as the `ground_quantile` quantile of the heights of the points
// within `ground_probe_radius_m` (x-y) of the centre (of the whole tile and margin when fewer than
// 10 points lie there). Two settings of the scans' pipeline do not apply to a map and are changed
// for the cloud: min_range_m is 0 (there is no vehicle at the virtual sensor) and the local map's
// radius_m is raised, when smaller, to the half-diagonal of a tile with its margin (nothing of the
// tile is dropped; nothing leaves the local map during the one scan). Voxels, clustering, segment
// sizes and ground removal are the scans'.
//
// The map is in the cloud's frame. Segments get frame = the tile's index, time 0, source 0.

#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "segmap/common/types.hpp"
#include "segmap/localization/localizer.hpp"
#include "segmap/description/segment_describer.hpp"
#include "segmap/recognition/segment_map.hpp"
#include "segmap/segmentation/pipeline.hpp"

namespace segmap::localization {

struct MapCloudConfig {
  double tile_size_m = 40.0;
  double tile_margin_m = 10.0;
  double ground_probe_radius_m = 5.0;
  double ground_quantile = 0.02;
  bool drop_non_finite = true;

  template <class V>
  void visit(V& v) {
    v.field("tile_size_m", tile_size_m,
            "Side of the square x-y tiles that a dense map cloud is segmented in, one virtual scan each [m]. With "
            "the margin, a tile's half-diagonal must stay within segmentation.ground_removal.max_range_m when ground "
            "removal is on (40 + 2 x 10: 42.4 m of the default 50).",
            {1.0, 10000.0});
    v.field("tile_margin_m", tile_margin_m,
            "Points this far around a tile are segmented with it, so that a segment whose centroid lies in the "
            "tile is whole when it reaches at most this far beyond the tile's edge [m].",
            {0.0, 1000.0});
    v.field("ground_probe_radius_m", ground_probe_radius_m,
            "The ground under a tile's virtual sensor is estimated from the points within this x-y distance of "
            "the tile's centre [m].",
            {0.1, 1000.0});
    v.field("ground_quantile", ground_quantile,
            "... as this quantile of their heights (0: the lowest point; a little above 0 ignores a few points "
            "below the ground).",
            {0.0, 1.0});
    v.field("drop_non_finite", drop_non_finite,
            "Points of the cloud file with a NaN or infinite coordinate are dropped and counted (a warning and "
            "map_cloud_non_finite_points in summary.yaml); false: they are an error.");
  }
};

struct MapCloudReport {
  std::size_t points = 0;
  std::size_t tiles = 0;            ///< tiles of the grid over the cloud's x-y extent
  std::size_t tiles_segmented = 0;  ///< tiles that hold points
  std::size_t segments_completed = 0;  ///< described segments of all tiles (before ownership)
  std::size_t segments_owned = 0;      ///< ... whose centroid lies in their tile
  std::size_t segments_inserted = 0;   ///< ... that the map's duplicate rule kept
  std::size_t rejected_vehicles = 0;
  /// The virtual sensor poses of the segmented tiles, in the cloud's frame.
  PoseList virtual_poses;
};

/// Segments `cloud` (the map's frame) into a segment map (see the top of this file), described by
/// `describer`, with `localizer`'s description settings (knn and verification do not matter here).
/// Same input, same output. Throws ConfigError on an invalid config, InputError on an empty
/// cloud or a non-finite point.
recognition::SegmentMap segment_map_cloud(const std::vector<Eigen::Vector3f>& cloud, const MapCloudConfig& config,
                                          const segmentation::SegmentationPipelineConfig& segmentation,
                                          const LocalizerConfig& localizer, description::SegmentDescriber& describer,
                                          const recognition::SegmentMapConfig& map_config,
                                          MapCloudReport* report = nullptr);

}  // namespace segmap::localization
