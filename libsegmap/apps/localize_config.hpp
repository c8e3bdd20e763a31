#pragma once
// segmap-localize's configuration file (configs/localize/*.yaml; `segmap-localize --print-config`), which
// segmap_node (libsegmap/ros) reads too: one struct, so that both take the same keys, types and ranges.

#include <string>

#include "segmap/config/fields.hpp"
#include "segmap/description/cnn_descriptor.hpp"
#include "segmap/description/segment_describer.hpp"
#include "segmap/localization/map_cloud.hpp"
#include "segmap/localization/multi_robot_system.hpp"
#include "segmap/localization/query_evaluation.hpp"
#include "segmap/localization/scan_context.hpp"
#include "segmap/localization/segmap_system.hpp"
#include "segmap/odometry/lidar_odometry.hpp"
#include "segmap/output/viewer.hpp"

namespace segmap::app {

// The system's keys (mode, map_scans, correct_map, segmentation, localizer, map, loop_closure,
// pose_graph) sit at the top level, as before the system was a library component.
struct LocalizeRunConfig {
  localization::SegMapSystemConfig system;
  int scan_stride = 1;
  int max_scans = 0;
  bool export_map = true;
  double reconstruction_threshold = 0.0;
  int mesh_max_triangles = 3000000;
  std::string descriptor = "eigen";
  description::EigenDescriberConfig eigen;
  description::CnnDescriberConfig cnn;
  localization::ScanContextConfig scan_context;
  localization::QueryEvaluationConfig evaluation;
  localization::MapCloudConfig map_cloud;
  localization::InterRobotConfig multi_robot;
  output::ViewerConfig viewer;
  odometry::LidarOdometryConfig odometry;

  template <class V>
  void visit(V& v) {
    system.visit(v);
    v.section("odometry", odometry,
              "online mode with --odometry lidar (the default without an odometry file): the LiDAR odometry front "
              "end (docs/odometry.md).");
    v.field("scan_stride", scan_stride, "Use every n-th scan of the sequence.", {1, 1000});
    v.field("max_scans", max_scans, "Stop after this many scans in total (0: all).", {0, 100000000});
    v.field("export_map", export_map,
            "online mode: write map.ply (the segment map's points, moved by the pose-graph correction) and, with a "
            "CNN that has a decoder, map_reconstruction.ply (the map decoded from its descriptors). Keeps the "
            "map segments' points in memory.");
    v.field("reconstruction_threshold", reconstruction_threshold,
            "map_reconstruction.ply: a decoded cell is occupied above this probability; 0 keeps, per segment, as "
            "many of the most probable cells as the segment occupies (robust while the decoder's probabilities are "
            "not calibrated: a briefly trained model may put no cell above 0.5).",
            {0.0, 1.0});
    v.field("mesh_max_triangles", mesh_max_triangles,
            "map_mesh.ply (the decoded map as a mesh, coloured by semantic class): at most this many triangles, "
            "the largest segments first (about 13 bytes each, plus 15 per vertex); 0: no mesh.",
            {0, 1000000000});
    v.choice("descriptor", descriptor, {"eigen", "cnn"},
             "Segment descriptor: eigenvalue features (no model) or the TorchScript CNN (--model).");
    v.section("eigen", eigen, "Eigenvalue descriptor.");
    v.section("cnn", cnn, "CNN descriptor (LibTorch).");
    v.section("scan_context", scan_context, "Scan Context baseline (--baseline scancontext).");
    v.section("evaluation", evaluation,
              "map-query: revisit queries, recall, precision and the precision-recall curve (pr_curve.csv); "
              "online: revisit scans.");
    v.section("map_cloud", map_cloud,
              "--map-cloud: segmenting a dense prior map cloud into a segment map (docs/localization.md, \"Prior "
              "dense maps\").");
    v.section("multi_robot", multi_robot,
              "--robots N with mode online: inter-robot constraints of the joint pose graph (docs/localization.md, "
              "\"Multi-robot\").");
    v.section("viewer", viewer,
              "online mode (one drive): the browser viewer viewer/index.html (docs/viewer.md) and its level of detail.");
  }
};

}  // namespace segmap::app
