// segmap_map_node: the central side of robots on separate machines (docs/ros.md, "Robots on separate machines").
// Each robot's segmap_node publishes the segments each scan added to its map (~segments_out, a segment cloud:
// segment_messages.hpp). This node keeps one recognition::SegmentMap per robot, in that robot's odometry frame
// (the same map config, so the same duplicate rule, as the robot's own map), and for each incoming message queries
// the sending robot's segments around that scan against every OTHER robot's map with the library's retrieval
// (SegmentMap::knn) and geometric verification (recognition::verify_candidates: consistency graph, maximum
// clique, Umeyama), as Localizer::localize does for MultiRobotSystem. An accepted association gives the transform
// between the two odometry frames. As MultiRobotSystem, the first link of a pair needs multi_robot.confirmations
// associations with multi_robot.min_consistent correspondences that agree on the transform, at least
// multi_robot.min_separation_m apart on both robots' paths; later ones are gated against the pair's estimate.
//
// Publishes ~constraints (a constraint cloud per accepted constraint), /tf <reference robot's odom> -> <robot K's
// odom> for each robot linked directly to the reference robot (the mean of the pair's accepted constraints), and
// ~constraint_markers. Counts the serialized bytes received per robot and writes ~report_yaml at SIGINT.

#include <algorithm>
#include <atomic>
#include <csignal>
#include <cstdio>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <unistd.h>
#include <unordered_map>
#include <vector>

#include <ros/ros.h>
#include <sensor_msgs/PointCloud2.h>
#include <std_msgs/String.h>
#include <tf2_ros/transform_broadcaster.h>
#include <visualization_msgs/MarkerArray.h>

#include "segmap/app/yaml_config.hpp"
#include "segmap/common/error.hpp"
#include "segmap/description/cnn_descriptor.hpp"
#include "segmap/description/segment_describer.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/recognition/geometric_verification.hpp"
#include "segmap/recognition/segment_map.hpp"
#include "node_config.hpp"
#include "node_signals.hpp"
#include "ros_convert.hpp"
#include "segment_messages.hpp"

using namespace segmap;
using namespace segmap::ros_node;
namespace fs = std::filesystem;

namespace {


struct FatalError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

std::string one_line(const std::string& s) { return app::printable(s, 2000); }

std::string pose_yaml(const Pose& p) {
  const Eigen::Quaterniond q(p.linear());
  char b[256];
  std::snprintf(b, sizeof b, "[%.6f, %.6f, %.6f, %.9f, %.9f, %.9f, %.9f]", p.translation().x(), p.translation().y(),
                p.translation().z(), q.x(), q.y(), q.z(), q.w());
  return b;
}

double angle_deg(const Pose& a, const Pose& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() * 180.0 / M_PI;
}

/// Mean of rigid transforms: mean translation, normalised sum of sign-aligned quaternions (close rotations).
Pose mean_pose(const std::vector<Pose>& ps) {
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector4d qs = Eigen::Vector4d::Zero();
  const Eigen::Quaterniond q0(ps.front().linear());
  for (const Pose& p : ps) {
    t += p.translation();
    Eigen::Quaterniond q(p.linear());
    if (q.dot(q0) < 0) q.coeffs() = -q.coeffs();
    qs += q.coeffs();
  }
  Pose out = Pose::Identity();
  out.translation() = t / double(ps.size());
  Eigen::Quaterniond q;
  q.coeffs() = qs.normalized();
  out.linear() = q.toRotationMatrix();
  return out;
}

struct Params {
  std::string config, model, report_yaml;
  std::vector<std::string> overrides, topics;
  int reference_robot = 0;
  /// Robot b's segments within this of its scan form the query. Twice the local map's radius (50 m): a segment is
  /// completed (and sent) only when it leaves the robot's local map, so the map segments of a place lie up to there.
  double query_radius_m = 100.0;
};

struct ScanInfo {
  Pose T_odom = Pose::Identity();
  double path = 0;  ///< odometry path from the robot's first known scan
};

struct Robot {
  int id = -1;  ///< from the messages' `robot` field
  std::string topic, frame;
  std::unique_ptr<recognition::SegmentMap> map;
  std::map<std::uint32_t, ScanInfo> scans;  ///< describing scans seen, by frame
  std::size_t messages = 0, bytes = 0, segments = 0, refused = 0;
  bool dim_error_logged = false;
  ros::Time first_stamp, last_stamp;
  ros::WallTime first_wall, last_wall;
  ros::Subscriber sub;
};

struct Accepted {
  ConstraintRecord c;
  ros::Time stamp;
};

/// One robot pair (lo < hi by index): constraints and candidates, transforms hi's frame -> lo's.
struct Pair {
  std::vector<Accepted> accepted, candidates;
  std::uint32_t last_query_frame[2] = {0, 0};
  bool any_query[2] = {false, false};
  bool linked() const { return !accepted.empty(); }
  Pose estimate() const {
    std::vector<Pose> ps;
    for (const auto& a : accepted) ps.push_back(a.c.T_frames);
    return mean_pose(ps);
  }
};

class MapNode {
 public:
  MapNode(ros::NodeHandle& nh, ros::NodeHandle& pnh, Params p, NodeRunConfig cfg,
          std::unique_ptr<description::SegmentDescriber> describer)
      : p_(std::move(p)), cfg_(std::move(cfg)), describer_(std::move(describer)) {
    dim_ = describer_->dim();
    robots_.resize(p_.topics.size());
    for (std::size_t i = 0; i < p_.topics.size(); ++i) {
      robots_[i].topic = p_.topics[i];
      robots_[i].map = std::make_unique<recognition::SegmentMap>(dim_, cfg_.system.map);
    }
    pairs_.resize(robots_.size() * robots_.size());
    constraints_pub_ = pnh.advertise<sensor_msgs::PointCloud2>("constraints", 100, /*latch=*/false);
    markers_pub_ = pnh.advertise<visualization_msgs::MarkerArray>("constraint_markers", 2, /*latch=*/true);
    // ~report: the report's YAML so far (latched), at most every 0.5 s when it changed.
    report_pub_ = pnh.advertise<std_msgs::String>("report", 1, /*latch=*/true);
    report_timer_ = nh.createWallTimer(ros::WallDuration(0.5), [this](const ros::WallTimerEvent&) {
      std::lock_guard<std::mutex> lock(mutex_);
      if (!report_dirty_) return;
      std_msgs::String m;
      m.data = report();
      report_pub_.publish(m);
      report_dirty_ = false;
    });
    for (std::size_t i = 0; i < robots_.size(); ++i) {
      robots_[i].sub = nh.subscribe<sensor_msgs::PointCloud2>(
          robots_[i].topic, 1000,
          boost::function<void(const sensor_msgs::PointCloud2ConstPtr&)>(
              [this, i](const sensor_msgs::PointCloud2ConstPtr& m) { on_segments(i, m); }),
          ros::VoidConstPtr(), ros::TransportHints().tcpNoDelay());
      robots_[i].topic = robots_[i].sub.getTopic();
    }
    std::ostringstream t;
    for (const auto& r : robots_) t << " " << r.topic;
    ROS_INFO_STREAM("segmap_map_node: ready: " << robots_.size() << " robots, segments on" << t.str() << ", descriptor "
                    << describer_->name() << " (" << dim_ << " values), reference robot " << p_.reference_robot);
  }

  void shutdown() {
    report_timer_.stop();
    for (auto& r : robots_) r.sub.shutdown();
    std::lock_guard<std::mutex> lock(mutex_);
    publish_tf();
    ROS_INFO_STREAM("segmap_map_node: " << summary());
    if (!p_.report_yaml.empty()) {
      io::write_file_atomic(p_.report_yaml, report());
      ROS_INFO_STREAM("segmap_map_node: report written to " << p_.report_yaml);
    }
    ros::WallDuration(0.3).sleep();
  }

 private:
  void on_segments(std::size_t ri, const sensor_msgs::PointCloud2ConstPtr& msg) {
    std::lock_guard<std::mutex> lock(mutex_);
    report_dirty_ = true;
    Robot& r = robots_[ri];
    const ros::WallTime now = ros::WallTime::now();
    // The bytes this robot sent: the serialized message (what TCPROS carries after its 4-byte length).
    r.bytes += ros::serialization::serializationLength(*msg);
    if (r.messages == 0) r.first_stamp = msg->header.stamp, r.first_wall = now;
    ++r.messages;
    r.last_stamp = msg->header.stamp, r.last_wall = now;
    std::vector<SegmentRecord> segs;
    const std::string where = "segments on " + r.topic;
    try {
      const io::PointCloud2View view = view_of(*msg);
      const int dim = segment_cloud_dim(view, where);
      if (dim != dim_) {
        ++r.refused;
        if (!r.dim_error_logged)
          ROS_ERROR_STREAM("segmap_map_node: " << where << " carry " << dim << "-value descriptors, this node's "
                           << describer_->name() << " descriptor has " << dim_
                           << ": refused (every robot and this node need the same ~model / descriptor)");
        r.dim_error_logged = true;
        return;
      }
      segs = decode_segment_cloud(view, where);
    } catch (const InputError& e) {
      ++r.refused;
      ROS_WARN_STREAM_THROTTLE(5.0, "segmap_map_node: " << r.refused << " messages refused on " << r.topic
                               << "; the last: " << one_line(e.what()));
      return;
    }
    if (segs.empty()) return;
    if (r.id < 0) r.id = segs.front().robot, r.frame = msg->header.frame_id;
    r.segments += segs.size();
    std::uint32_t newest = 0;
    for (auto& s : segs) {
      if (!r.scans.count(s.frame)) {
        ScanInfo info;
        info.T_odom = s.T_odom_sensor;
        const auto next = r.scans.lower_bound(s.frame);
        if (next != r.scans.begin()) {
          const auto prev = std::prev(next);
          info.path = prev->second.path + (s.T_odom_sensor.translation() - prev->second.T_odom.translation()).norm();
        }
        r.scans[s.frame] = info;
      }
      newest = std::max(newest, s.frame);
      recognition::MapSegment m;
      m.id = s.id;
      m.centroid = s.centroid.cast<double>();
      m.frame = s.frame;
      m.time = s.time;
      m.semantic_class = s.semantic_class;
      m.source = static_cast<std::uint16_t>(ri);
      r.map->insert(std::move(m), s.descriptor);
    }
    for (std::size_t ra = 0; ra < robots_.size(); ++ra)
      if (ra != ri && robots_[ra].map->size() > 0) query(ri, newest, ra, msg->header.stamp);
  }

  /// Robot b's segments around its scan `frame_b` against robot a's map: retrieval and geometric verification.
  void query(std::size_t b, std::uint32_t frame_b, std::size_t a, const ros::Time& stamp) {
    Robot& B = robots_[b];
    Robot& A = robots_[a];
    const Pose O_b = B.scans.at(frame_b).T_odom;
    const auto& lc = cfg_.system.localizer;
    std::vector<std::uint32_t> slots = B.map->within(O_b.translation(), p_.query_radius_m);
    std::sort(slots.begin(), slots.end());
    if (slots.size() < static_cast<std::size_t>(lc.min_local_segments)) return;
    const std::size_t lo = std::min(a, b), hi = std::max(a, b);
    Pair& pair = pairs_[lo * robots_.size() + hi];
    const int side = b == hi ? 1 : 0;
    if (pair.any_query[side] &&
        frame_b < pair.last_query_frame[side] + static_cast<std::uint32_t>(cfg_.system.loop_closure.min_scans_between_closures))
      return;
    DescriptorMatrix q(dim_, static_cast<Eigen::Index>(slots.size()));
    recognition::Point3List local_c;
    for (std::size_t i = 0; i < slots.size(); ++i) {
      q.col(static_cast<Eigen::Index>(i)) = B.map->descriptor(slots[i]);
      local_c.push_back(B.map->centroid(slots[i]));
    }
    const auto nn = A.map->knn(q, static_cast<std::size_t>(lc.knn));
    std::unordered_map<std::uint32_t, std::uint32_t> compact;
    recognition::Point3List map_c;
    std::vector<std::uint32_t> slot_of;
    std::vector<recognition::Candidate> cands;
    for (std::size_t l = 0; l < nn.size(); ++l)
      for (const auto& n : nn[l]) {
        auto [it, inserted] = compact.emplace(n.index, static_cast<std::uint32_t>(map_c.size()));
        if (inserted) map_c.push_back(A.map->centroid(n.index)), slot_of.push_back(n.index);
        cands.push_back({static_cast<std::uint32_t>(l), it->second, n.distance});
      }
    const recognition::Verification v = recognition::verify_candidates(local_c, map_c, std::move(cands), lc.verification);
    ++queries_;
    max_clique_ = std::max(max_clique_, v.clique_size);
    if (!v.accepted) return;
    ++associations_;
    std::vector<std::uint32_t> frames;
    for (const auto& c : v.inliers) frames.push_back(static_cast<std::uint32_t>(A.map->entry(slot_of[c.map]).frame));
    std::nth_element(frames.begin(), frames.begin() + static_cast<std::ptrdiff_t>(frames.size() / 2), frames.end());
    const std::uint32_t frame_a = frames[frames.size() / 2];
    const auto ia = A.scans.find(frame_a);
    if (ia == A.scans.end()) return;
    // Canonical: T_frames maps hi's odometry frame onto lo's.
    ConstraintRecord c;
    c.robot_a = static_cast<std::uint16_t>(lo), c.robot_b = static_cast<std::uint16_t>(hi);
    c.inliers = static_cast<std::uint32_t>(v.clique_size);
    const Pose T = b == hi ? v.T_map_local : Pose(v.T_map_local.inverse());
    c.T_frames = T;
    c.frame_a = b == hi ? frame_a : frame_b;
    c.frame_b = b == hi ? frame_b : frame_a;
    const Pose O_lo = robots_[lo].scans.at(c.frame_a).T_odom, O_hi = robots_[hi].scans.at(c.frame_b).T_odom;
    c.T_ab = O_lo.inverse() * T * O_hi;
    const auto& mr = cfg_.multi_robot;
    const double frac = cfg_.system.loop_closure.max_correction_fraction;
    const auto path_between = [&](const Accepted& x) {
      return std::abs(robots_[lo].scans.at(x.c.frame_a).path - robots_[lo].scans.at(c.frame_a).path) +
             std::abs(robots_[hi].scans.at(x.c.frame_b).path - robots_[hi].scans.at(c.frame_b).path);
    };
    // x and c agree: x's transform predicts c's relative pose (and c's x's) within the floor plus the drift allowance.
    const auto agree = [&](const Accepted& x, double sep) {
      const auto off = [&](const ConstraintRecord& u, const ConstraintRecord& w) {
        const Pose pred = robots_[lo].scans.at(w.frame_a).T_odom.inverse() * u.T_frames * robots_[hi].scans.at(w.frame_b).T_odom;
        return Pose(pred.inverse() * w.T_ab);
      };
      const Pose d1 = off(x.c, c), d2 = off(c, x.c);
      const double off_m = std::max(d1.translation().norm(), d2.translation().norm());
      return off_m <= mr.agree_floor_m + frac * sep &&
             angle_deg(Pose::Identity(), d1) <= mr.agree_floor_deg + mr.agree_deg_per_m * sep;
    };
    bool accept = false;
    if (pair.linked()) {
      // Gated against the pair's nearest accepted constraint, like an intra-robot closure.
      const Accepted* nearest = nullptr;
      double best = 1e300;
      for (const auto& x : pair.accepted)
        if (path_between(x) < best) best = path_between(x), nearest = &x;
      accept = agree(*nearest, best);
      if (!accept) ++pair_gated_;
    } else {
      if (v.clique_size < static_cast<std::size_t>(mr.min_consistent)) {
        ++below_min_consistent_;
        return;
      }
      std::vector<std::size_t> agreeing;
      for (std::size_t i = 0; i < pair.candidates.size(); ++i) {
        const Accepted& x = pair.candidates[i];
        const double sep_lo = std::abs(robots_[lo].scans.at(x.c.frame_a).path - robots_[lo].scans.at(c.frame_a).path);
        const double sep_hi = std::abs(robots_[hi].scans.at(x.c.frame_b).path - robots_[hi].scans.at(c.frame_b).path);
        if (std::min(sep_lo, sep_hi) < mr.min_separation_m) continue;
        if (agree(x, sep_lo + sep_hi)) agreeing.push_back(i);
      }
      if (agreeing.size() + 1 < static_cast<std::size_t>(mr.confirmations)) {
        pair.candidates.push_back({c, stamp});
        if (pair.candidates.size() > static_cast<std::size_t>(mr.max_candidates)) pair.candidates.erase(pair.candidates.begin());
        return;
      }
      for (std::size_t i : agreeing) publish_constraint(pair, pair.candidates[i]);
      for (auto i = agreeing.rbegin(); i != agreeing.rend(); ++i)
        pair.candidates.erase(pair.candidates.begin() + static_cast<std::ptrdiff_t>(*i));
      accept = true;
      ROS_INFO_STREAM("segmap_map_node: robots " << robots_[lo].id << " and " << robots_[hi].id << " linked ("
                      << agreeing.size() + 1 << " agreeing associations)");
    }
    if (!accept) return;
    pair.last_query_frame[side] = frame_b;
    pair.any_query[side] = true;
    publish_constraint(pair, {c, stamp});
    publish_tf();
  }

  void publish_constraint(Pair& pair, const Accepted& x) {
    pair.accepted.push_back(x);
    ConstraintRecord wire = x.c;  // robots by their ~robot_id on the wire (indices here)
    wire.robot_a = static_cast<std::uint16_t>(robots_[x.c.robot_a].id);
    wire.robot_b = static_cast<std::uint16_t>(robots_[x.c.robot_b].id);
    sensor_msgs::PointCloud2 m = to_cloud_msg(encode_constraint_cloud({wire}), 1, robots_[x.c.robot_a].frame);
    m.header.stamp = x.stamp;
    constraints_pub_.publish(m);
    // Markers: a line per constraint, from the anchor scan to the query scan, in robot_a's frame.
    visualization_msgs::MarkerArray arr;
    int mid = 0;
    for (std::size_t lo = 0; lo < robots_.size(); ++lo)
      for (std::size_t hi = lo + 1; hi < robots_.size(); ++hi) {
        const Pair& p = pairs_[lo * robots_.size() + hi];
        if (p.accepted.empty()) continue;
        visualization_msgs::Marker mk;
        mk.header.frame_id = robots_[lo].frame;
        mk.header.stamp = x.stamp;
        mk.ns = "inter_robot_constraints";
        mk.id = mid++;
        mk.type = visualization_msgs::Marker::LINE_LIST;
        mk.action = visualization_msgs::Marker::ADD;
        mk.pose.orientation.w = 1.0;
        mk.scale.x = 0.3;
        mk.color.r = 0.2f, mk.color.g = 0.9f, mk.color.b = 0.3f, mk.color.a = 1.0f;
        for (const auto& y : p.accepted) {
          const Eigen::Vector3d pa = robots_[lo].scans.at(y.c.frame_a).T_odom.translation();
          const Eigen::Vector3d pb = y.c.T_frames * robots_[hi].scans.at(y.c.frame_b).T_odom.translation();
          geometry_msgs::Point g;
          g.x = pa.x(), g.y = pa.y(), g.z = pa.z();
          mk.points.push_back(g);
          g.x = pb.x(), g.y = pb.y(), g.z = pb.z();
          mk.points.push_back(g);
        }
        arr.markers.push_back(mk);
      }
    markers_pub_.publish(arr);
  }

  std::optional<std::size_t> reference_index() const {
    for (std::size_t i = 0; i < robots_.size(); ++i)
      if (robots_[i].id == p_.reference_robot) return i;
    return std::nullopt;
  }

  /// T: robot k's odometry frame -> the reference robot's, for robots linked directly to it.
  std::map<std::size_t, Pose> reference_transforms() const {
    std::map<std::size_t, Pose> out;
    const auto ref = reference_index();
    if (!ref) return out;
    for (std::size_t k = 0; k < robots_.size(); ++k) {
      if (k == *ref) continue;
      const std::size_t lo = std::min(k, *ref), hi = std::max(k, *ref);
      const Pair& p = pairs_[lo * robots_.size() + hi];
      if (!p.linked()) continue;
      const Pose T = p.estimate();  // hi -> lo
      out[k] = k == hi ? T : Pose(T.inverse());
    }
    return out;
  }

  void publish_tf() {
    const auto ref = reference_index();
    if (!ref) return;
    std::vector<geometry_msgs::TransformStamped> tfs;
    for (const auto& [k, T] : reference_transforms()) {
      geometry_msgs::TransformStamped t;
      t.header.stamp = std::max(robots_[k].last_stamp, robots_[*ref].last_stamp);
      t.header.frame_id = robots_[*ref].frame;
      t.child_frame_id = robots_[k].frame;
      t.transform = to_transform_msg(T);
      tfs.push_back(t);
    }
    if (!tfs.empty()) tf_.sendTransform(tfs);
  }

  std::string summary() const {
    std::ostringstream s;
    s << queries_ << " queries";
    for (const auto& r : robots_)
      s << "; robot " << r.id << " (" << r.topic << "): " << r.messages << " messages, " << r.bytes << " bytes, "
        << r.segments << " segments, " << r.refused << " refused";
    std::size_t n = 0;
    for (const auto& p : pairs_) n += p.accepted.size();
    s << "; constraints " << n << ", gated " << pair_gated_;
    return s.str();
  }

  std::string report() const {
    std::ostringstream s;
    char b[512];
    s << "descriptor: {name: " << describer_->name() << ", dim: " << dim_ << "}\n";
    s << "segment_point_step_bytes: " << segment_point_step(dim_) << "\nqueries: " << queries_
      << "\nassociations: " << associations_ << "\nassociations_below_min_consistent: " << below_min_consistent_
      << "\nlargest_clique: " << max_clique_ << "\nrobots:\n";
    double total_kBps = 0;
    for (const auto& r : robots_) {
      const double span = r.messages > 1 ? (r.last_stamp - r.first_stamp).toSec() : 0.0;
      const double wall = r.messages > 1 ? (r.last_wall - r.first_wall).toSec() : 0.0;
      const double kBps = span > 0 ? r.bytes / 1000.0 / span : 0.0;
      total_kBps += kBps;
      std::snprintf(b, sizeof b,
                    "  - {robot: %d, topic: \"%s\", frame: \"%s\", messages: %zu, bytes: %zu, segments: %zu, refused: %zu, "
                    "span_s: %.3f, wall_span_s: %.3f, kB_per_s: %.4f, bytes_per_segment: %.2f, map_segments: %zu}\n",
                    r.id, r.topic.c_str(), r.frame.c_str(), r.messages, r.bytes, r.segments, r.refused, span, wall, kBps,
                    r.segments ? double(r.bytes) / double(r.segments) : 0.0, r.map->size());
      s << b;
    }
    std::snprintf(b, sizeof b, "kB_per_s_total: %.4f\n", total_kBps);
    s << b << "pairs:\n";
    for (std::size_t lo = 0; lo < robots_.size(); ++lo)
      for (std::size_t hi = lo + 1; hi < robots_.size(); ++hi) {
        const Pair& p = pairs_[lo * robots_.size() + hi];
        s << "  - {robot_a: " << robots_[lo].id << ", robot_b: " << robots_[hi].id << ", constraints: " << p.accepted.size()
          << ", candidates_unconfirmed: " << p.candidates.size() << ", linked: " << (p.linked() ? "true" : "false");
        if (p.linked()) s << ", T_a_b: " << pose_yaml(p.estimate()) << ", first_T_a_b: " << pose_yaml(p.accepted.front().c.T_frames);
        s << "}\n";
      }
    s << "gated: " << pair_gated_ << "\nreference_robot: " << p_.reference_robot << "\ntransforms:\n";
    const auto ref = reference_index();
    for (const auto& [k, T] : reference_transforms())
      s << "  - {parent: \"" << robots_[*ref].frame << "\", child: \"" << robots_[k].frame << "\", robot: " << robots_[k].id
        << ", T: " << pose_yaml(T) << "}\n";
    return s.str();
  }

  Params p_;
  NodeRunConfig cfg_;
  std::unique_ptr<description::SegmentDescriber> describer_;
  int dim_ = 0;
  std::mutex mutex_;
  std::vector<Robot> robots_;
  std::vector<Pair> pairs_;
  std::size_t queries_ = 0, pair_gated_ = 0, associations_ = 0, below_min_consistent_ = 0, max_clique_ = 0;
  ros::Publisher constraints_pub_, markers_pub_, report_pub_;
  ros::WallTimer report_timer_;
  bool report_dirty_ = false;
  tf2_ros::TransformBroadcaster tf_;
};

Params read_params(ros::NodeHandle& pnh) {
  Params p;
  if (!pnh.getParam("config", p.config) || p.config.empty())
    throw FatalError("~config is required: a YAML file in the format of segmap-localize --config");
  pnh.getParam("model", p.model);
  pnh.getParam("report_yaml", p.report_yaml);
  pnh.param("reference_robot", p.reference_robot, p.reference_robot);
  pnh.param("query_radius", p.query_radius_m, p.query_radius_m);
  if (!(p.query_radius_m > 0 && p.query_radius_m < 1e5)) throw FatalError("~query_radius must be in (0, 1e5) m");
  int n = 0;
  std::string one;
  if (pnh.getParam("robots", p.topics)) {
  } else if (pnh.getParam("robots", one)) {  // one string of topics separated by spaces or commas (_robots:=...)
    for (char& c : one)
      if (c == ',') c = ' ';
    std::istringstream in(one);
    for (std::string t; in >> t;) p.topics.push_back(t);
  } else if (pnh.getParam("robots", n)) {
    if (n < 2 || n > 1000) throw FatalError("~robots: a count must be in [2, 1000]");
    for (int k = 0; k < n; ++k) p.topics.push_back("/robot" + std::to_string(k) + "/segmap_node/segments_out");
  } else {
    throw FatalError("~robots is required: a list of segment topics, or a count N (/robotK/segmap_node/segments_out)");
  }
  if (p.topics.size() < 2) throw FatalError("~robots needs at least two segment topics");
  if (pnh.hasParam("set")) {
    std::vector<std::string> list;
    std::string joined;
    if (pnh.getParam("set", list)) {
      p.overrides = list;
    } else if (pnh.getParam("set", joined)) {
      std::istringstream in(joined);
      for (std::string s; in >> s;) p.overrides.push_back(s);
    } else {
      throw FatalError("~set must be a list of key=value strings or one string of them separated by spaces");
    }
  }
  return p;
}

}  // namespace

int main(int argc, char** argv) {
  ros::init(argc, argv, "segmap_map_node", ros::init_options::NoSigintHandler);
  install_shutdown_signals();
  ros::NodeHandle nh, pnh("~");
  std::unique_ptr<MapNode> node;
  try {
    Params p = read_params(pnh);
    NodeRunConfig cfg = load_node_config(p.config, p.model, p.overrides, "segmap_map_node");
    std::unique_ptr<description::SegmentDescriber> describer = make_node_describer(cfg, p.model);
    node = std::make_unique<MapNode>(nh, pnh, std::move(p), std::move(cfg), std::move(describer));
  } catch (const std::exception& e) {
    ROS_FATAL_STREAM("segmap_map_node: " << one_line(e.what()));
    ros::shutdown();
    return 1;
  }
  ros::AsyncSpinner spinner(1);
  spinner.start();
  while (!shutdown_requested() && ros::ok()) ros::WallDuration(0.05).sleep();
  if (shutdown_requested()) ROS_INFO("segmap_map_node: signal received: finishing");
  spinner.stop();
  int code = 0;
  try {
    node->shutdown();
  } catch (const std::exception& e) {
    ROS_FATAL_STREAM("segmap_map_node: " << one_line(e.what()));
    code = 1;
  }
  node.reset();
  ros::shutdown();
  return code;
}
