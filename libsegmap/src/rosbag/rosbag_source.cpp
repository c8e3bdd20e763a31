// ROS 1 bags as scan sources (open_bag_source) and KITTI sequences written as bags (write_bag).
//
// Reading. open_bag_source makes one pass (one rosbag::View) over the messages it needs: the clouds'
// topic, the odometry topic, /tf and /tf_static. Of each cloud it reads only the header and the
// layout (CloudLayout, deserialized by rosbag straight from its chunk buffer: the points are skipped,
// not copied) and keeps the message's rosbag::MessageInstance (where the message is in the bag, a
// few dozen bytes); no cloud is kept in memory. A read copies that one message's bytes out of the
// bag under a mutex (rosbag::Bag is not thread-safe: reading a message moves its file position and
// its chunk buffer) and decodes them outside it, so that threads decode in parallel.
//
// Writing. Uncompressed chunks: float32 x y z intensity records compress poorly (LZ4 saves little
// on KITTI-layout .bin files of the same records as the clouds written here), LZ4 would cost CPU
// on every write and on every read of a scan, and an uncompressed bag is read by every ROS 1 tool
// and version.

#include "segmap/common/printable.hpp"
#include "segmap/io/rosbag_source.hpp"

#include <algorithm>
#include <cinttypes>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <system_error>
#include <utility>
#include <vector>

#include <geometry_msgs/TransformStamped.h>
#include <nav_msgs/Odometry.h>
#include <rosbag/bag.h>
#include <rosbag/exceptions.h>
#include <rosbag/view.h>
#include <ros/serialization.h>
#include <sensor_msgs/PointCloud2.h>
#include <tf2/buffer_core.h>
#include <tf2/exceptions.h>
#include <tf2_msgs/TFMessage.h>

#include "segmap/common/error.hpp"
#include "segmap/io/atomic_file.hpp"
#include "segmap/io/point_cloud2.hpp"

namespace segmap::io {

namespace {

const char* const kTfTopic = "/tf";
const char* const kTfStaticTopic = "/tf_static";

// ---------------------------------------------------------------------------------------------
// Small helpers

/// A message from a library (rosbag, tf2) on one line, cut short.
std::string one_line(const std::string& s) {
  std::string out = s.size() > 300 ? s.substr(0, 300) + "..." : s;
  for (char& c : out)
    if (c == '\n' || c == '\r' || c == '\t') c = ' ';
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}


std::string stamp_text(const ros::Time& t) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%" PRIu32 ".%09" PRIu32, t.sec, t.nsec);
  return buf;
}

std::string seconds_text(double s) {
  char buf[40];
  std::snprintf(buf, sizeof buf, "%.9g", s);
  return buf;
}

/// tf2 refuses frame ids starting with '/', which tf (ROS 1's first transform library) wrote.
std::string frame_id(const std::string& f) {
  std::size_t i = 0;
  while (i < f.size() && f[i] == '/') ++i;
  return f.substr(i);
}

std::int64_t nanoseconds_between(const ros::Time& a, const ros::Time& b) {  // b - a
  return static_cast<std::int64_t>(b.toNSec()) - static_cast<std::int64_t>(a.toNSec());
}

/// A sensor_msgs/PointCloud2 message without its points: what the index needs, read by
/// MessageInstance::instantiate straight from rosbag's chunk buffer (the points are skipped, not
/// copied), and by the reader from the message's bytes (`view.data` then points into them).
struct CloudLayout {
  ros::Time stamp;
  std::string frame_id;
  PointCloud2View view;
};

}  // namespace
}  // namespace segmap::io

namespace ros {
namespace message_traits {
// CloudLayout reads PointCloud2 messages: it has their type and definition.
template <>
struct MD5Sum<segmap::io::CloudLayout> {
  static const char* value() { return MD5Sum<sensor_msgs::PointCloud2>::value(); }
  static const char* value(const segmap::io::CloudLayout&) { return value(); }
};
template <>
struct DataType<segmap::io::CloudLayout> {
  static const char* value() { return DataType<sensor_msgs::PointCloud2>::value(); }
  static const char* value(const segmap::io::CloudLayout&) { return value(); }
};
template <>
struct Definition<segmap::io::CloudLayout> {
  static const char* value() { return Definition<sensor_msgs::PointCloud2>::value(); }
  static const char* value(const segmap::io::CloudLayout&) { return value(); }
};
}  // namespace message_traits

namespace serialization {
/// PointCloud2 as ROS 1 serializes it: header (seq, stamp, frame_id), height, width, fields (name,
/// offset, datatype, count), is_bigendian, point_step, row_step, data, is_dense. Bounds-checked by
/// the stream (StreamOverrunException), and a corrupt field count is refused before anything is
/// allocated for it.
template <>
struct Serializer<segmap::io::CloudLayout> {
  template <typename Stream>
  static void read(Stream& stream, segmap::io::CloudLayout& m) {
    std::uint32_t seq = 0, nfields = 0, data_size = 0;
    std::uint8_t bigendian = 0, dense = 0;
    stream.next(seq);
    stream.next(m.stamp);
    stream.next(m.frame_id);
    stream.next(m.view.height);
    stream.next(m.view.width);
    stream.next(nfields);
    if (nfields > stream.getLength() / 13)  // a field takes at least 13 bytes
      throw StreamOverrunException("corrupt PointCloud2: " + std::to_string(nfields) + " fields in " +
                                   std::to_string(stream.getLength()) + " bytes");
    m.view.fields.resize(nfields);
    for (segmap::io::PointField2& f : m.view.fields) {
      stream.next(f.name);
      stream.next(f.offset);
      stream.next(f.datatype);
      stream.next(f.count);
    }
    stream.next(bigendian);
    m.view.is_bigendian = bigendian != 0;
    stream.next(m.view.point_step);
    stream.next(m.view.row_step);
    stream.next(data_size);
    m.view.data = stream.advance(data_size);
    m.view.data_size = data_size;
    stream.next(dense);
  }
  template <typename Stream>
  static void write(Stream&, const segmap::io::CloudLayout&) = delete;
  static std::uint32_t serializedLength(const segmap::io::CloudLayout&) = delete;
};
}  // namespace serialization
}  // namespace ros

namespace segmap::io {
namespace {

/// The layout (and, with `bytes` kept, the points) of a serialized PointCloud2. Throws InputError
/// starting with `where`.
CloudLayout parse_cloud(std::vector<std::uint8_t>& bytes, const std::string& where) {
  CloudLayout m;
  try {
    ros::serialization::IStream stream(bytes.data(), static_cast<std::uint32_t>(bytes.size()));
    ros::serialization::deserialize(stream, m);
  } catch (const std::exception& e) {
    throw InputError(where + ": truncated or corrupt PointCloud2 message (" + std::to_string(bytes.size()) +
                     " bytes): " + one_line(e.what()));
  }
  return m;
}

/// The serialized bytes of a message (the caller serializes access to its bag).
void read_message_bytes(const rosbag::MessageInstance& m, std::vector<std::uint8_t>& out) {
  const std::uint32_t size = m.size();
  out.resize(size);
  ros::serialization::OStream stream(out.data(), size);
  m.write(stream);
}

bool is_valid_rotation(double x, double y, double z, double w) {
  const double n2 = x * x + y * y + z * z + w * w;
  return std::isfinite(n2) && std::fabs(n2 - 1.0) <= 0.01;  // tf2's own limit for a quaternion
}

Pose pose_from(double tx, double ty, double tz, double qx, double qy, double qz, double qw) {
  Pose T = Pose::Identity();
  T.linear() = Eigen::Quaterniond(qw, qx, qy, qz).normalized().toRotationMatrix();
  T.translation() = Eigen::Vector3d(tx, ty, tz);
  return T;
}

Pose pose_from(const geometry_msgs::Transform& t) {
  return pose_from(t.translation.x, t.translation.y, t.translation.z, t.rotation.x, t.rotation.y, t.rotation.z,
                   t.rotation.w);
}

Pose pose_from(const geometry_msgs::Pose& p) {
  return pose_from(p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y, p.orientation.z,
                   p.orientation.w);
}

/// Deserializes a small message (odometry, transforms) from its bytes with ROS's serializer.
template <class Message>
Message deserialize(std::vector<std::uint8_t>& bytes) {
  Message msg;
  ros::serialization::IStream stream(bytes.data(), static_cast<std::uint32_t>(bytes.size()));
  ros::serialization::deserialize(stream, msg);
  return msg;
}

// ---------------------------------------------------------------------------------------------
// The reader

class BagScanReader final : public ScanReader {
 public:
  BagScanReader(std::unique_ptr<rosbag::Bag> bag, std::vector<rosbag::MessageInstance> messages,
                std::string bag_name, std::string topic, PointCloud2Options options)
      : bag_(std::move(bag)),
        messages_(std::move(messages)),
        bag_name_(std::move(bag_name)),
        topic_(std::move(topic)),
        options_(std::move(options)) {}

  RawScan read(std::size_t frame) const override {
    if (frame >= messages_.size())
      throw InputError(bag_name_ + ":" + topic_ + ": no scan " + std::to_string(frame) + " (" +
                       std::to_string(messages_.size()) + " scans)");
    const std::string where = name(frame);
    std::vector<std::uint8_t> bytes;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      try {
        read_message_bytes(messages_[frame], bytes);
      } catch (const std::exception& e) {  // rosbag's, or ros::serialization's overrun
        throw InputError(where + ": cannot read the message: " + one_line(e.what()));
      }
    }
    const CloudLayout m = parse_cloud(bytes, where);
    PointCloud2Options options = options_;
    options.stamp_s = m.stamp.toSec();
    return decode_point_cloud2(m.view, where, options);
  }

  std::string name(std::size_t frame) const override {
    return bag_name_ + ":" + topic_ + " message " + std::to_string(frame);
  }

 private:
  // The messages point into the bag (its connections and this object), which stays where it is.
  std::unique_ptr<rosbag::Bag> bag_;
  std::vector<rosbag::MessageInstance> messages_;
  std::string bag_name_, topic_;
  PointCloud2Options options_;
  mutable std::mutex mutex_;  // guards *bag_: reading a message moves its file position and chunk buffer
};

// ---------------------------------------------------------------------------------------------
// Opening

struct TopicInfo {
  std::set<std::string> datatypes;
  std::set<std::string> md5sums;
};

struct OdometryMessage {
  ros::Time stamp;
  Pose pose;  // T_frame_child
};

struct TfTransform {
  geometry_msgs::TransformStamped t;
  bool is_static = false;
};

class BagOpener {
 public:
  BagOpener(const fs::path& bag, const BagSourceConfig& config) : path_(bag), name_(bag.string()), config_(config) {}

  SourceDescription open();

 private:
  [[noreturn]] void fail(const std::string& what) const { throw InputError(name_ + ": " + what); }
  std::string topic_list() const;
  /// The bag's name for `topic` (also found without its leading '/'), or "".
  std::string resolve(const std::string& topic) const;
  void check_type(const std::string& topic, const char* datatype, const char* md5, const char* what) const;
  void read_bytes(const rosbag::MessageInstance& m, const std::string& where);
  void index(const rosbag::Bag& bag);
  void on_cloud(const rosbag::MessageInstance& m);
  void on_odometry(const rosbag::MessageInstance& m);
  void on_tf(const rosbag::MessageInstance& m, bool is_static);
  std::string scan_text(std::size_t frame) const;
  double scan_period() const;
  PoseList poses_from_odometry() const;
  PoseList poses_from_tf() const;

  fs::path path_;
  std::string name_;
  BagSourceConfig config_;
  PointCloud2Options options_;
  std::map<std::string, TopicInfo> topics_;
  std::string topic_, odometry_topic_;

  // The index.
  std::vector<std::uint8_t> buffer_;
  std::vector<rosbag::MessageInstance> messages_;
  std::vector<ros::Time> stamps_;
  std::vector<std::string> frames_;  // each cloud's frame_id
  std::vector<std::size_t> empty_;
  bool any_point_times_ = false;
  std::vector<OdometryMessage> odometry_;
  std::string odometry_frame_, odometry_child_;
  std::vector<TfTransform> tf_;
  std::size_t tf_messages_ = 0, tf_static_messages_ = 0;
};

std::string BagOpener::topic_list() const {
  if (topics_.empty()) return "the bag has no topics";
  std::string s = "the bag's topics:";
  std::size_t n = 0;
  for (const auto& [topic, info] : topics_) {
    if (++n > 30) {
      s += " ... (" + std::to_string(topics_.size()) + " topics)";
      break;
    }
    s += " " + printable(topic) + " (" + printable(info.datatypes.empty() ? "?" : *info.datatypes.begin()) + ")";
  }
  return s;
}

std::string BagOpener::resolve(const std::string& topic) const {
  if (topics_.count(topic)) return topic;
  if (!topic.empty() && topic[0] != '/' && topics_.count("/" + topic)) return "/" + topic;
  return {};
}

void BagOpener::check_type(const std::string& topic, const char* datatype, const char* md5, const char* what) const {
  const TopicInfo& info = topics_.at(topic);
  for (const std::string& t : info.datatypes)
    if (t != datatype)
      fail("topic " + printable(topic) + " holds " + printable(t) + " messages, not " + datatype + " (" + what + ")");
  for (const std::string& m : info.md5sums)
    if (m != md5 && m != "*")
      fail("topic " + printable(topic) + " holds " + datatype + " messages of another definition (MD5 " +
           printable(m) + ", this build reads " + md5 + ")");
}

void BagOpener::read_bytes(const rosbag::MessageInstance& m, const std::string& where) {
  try {
    read_message_bytes(m, buffer_);
  } catch (const std::exception& e) {
    throw InputError(where + ": cannot read the message: " + one_line(e.what()));
  }
}

std::string BagOpener::scan_text(std::size_t frame) const {
  return "scan " + std::to_string(frame) + " (" + topic_ + " message " + std::to_string(frame) + ", header.stamp " +
         stamp_text(stamps_[frame]) + ")";
}

void BagOpener::on_cloud(const rosbag::MessageInstance& m) {
  const std::size_t index = messages_.size();
  const std::string where = name_ + ":" + topic_ + " message " + std::to_string(index);
  boost::shared_ptr<CloudLayout> layout_msg;
  try {
    layout_msg = m.instantiate<CloudLayout>();
  } catch (const std::exception& e) {  // rosbag's, or the stream's overrun
    throw InputError(where + ": cannot read the message, truncated or corrupt: " + one_line(e.what()));
  }
  if (!layout_msg) throw InputError(where + ": not a sensor_msgs/PointCloud2 message");
  const CloudLayout& c = *layout_msg;
  if (c.stamp.nsec >= 1000000000u)
    throw InputError(where + ": header.stamp has " + std::to_string(c.stamp.nsec) + " nanoseconds (over 1e9)");
  // The layout is checked here, once, by the decoder itself (no points: height 0); the points are
  // decoded when the scan is read.
  PointCloud2View layout = c.view;
  layout.height = 0;
  layout.data = nullptr;
  layout.data_size = 0;
  decode_point_cloud2(layout, where, options_);
  if (static_cast<std::uint64_t>(c.view.data_size) != static_cast<std::uint64_t>(c.view.height) * c.view.row_step)
    throw InputError(where + ": data holds " + std::to_string(c.view.data_size) + " bytes, not height " +
                     std::to_string(c.view.height) + " x row_step " + std::to_string(c.view.row_step));
  if (index > 0 && !(c.stamp > stamps_.back()))
    fail(topic_ + " message " + std::to_string(index) + " has header.stamp " + stamp_text(c.stamp) + ", not after message " +
         std::to_string(index - 1) + "'s " + stamp_text(stamps_.back()) + ": the scans' stamps must strictly increase");
  for (const PointField2& f : c.view.fields)
    for (const std::string& name : point_time_field_names())
      if (f.name == name) any_point_times_ = true;
  if (static_cast<std::uint64_t>(c.view.height) * c.view.width == 0) empty_.push_back(index);
  stamps_.push_back(c.stamp);
  frames_.push_back(frame_id(c.frame_id));
  messages_.push_back(m);
}

void BagOpener::on_odometry(const rosbag::MessageInstance& m) {
  const std::size_t index = odometry_.size();
  const std::string where = name_ + ":" + odometry_topic_ + " message " + std::to_string(index);
  read_bytes(m, where);
  nav_msgs::Odometry msg;
  try {
    msg = deserialize<nav_msgs::Odometry>(buffer_);
  } catch (const std::exception& e) {
    throw InputError(where + ": corrupt nav_msgs/Odometry message: " + one_line(e.what()));
  }
  const std::string frame = frame_id(msg.header.frame_id), child = frame_id(msg.child_frame_id);
  if (child.empty()) throw InputError(where + ": the odometry has no child_frame_id (the frame whose pose it gives)");
  if (index == 0) {
    odometry_frame_ = frame;
    odometry_child_ = child;
  } else if (frame != odometry_frame_ || child != odometry_child_) {
    throw InputError(where + ": the pose of frame '" + printable(child) + "' in '" + printable(frame) +
                     "', but the messages before give '" + printable(odometry_child_) + "' in '" +
                     printable(odometry_frame_) + "'");
  }
  if (index > 0 && !(msg.header.stamp > odometry_.back().stamp))
    throw InputError(where + ": header.stamp " + stamp_text(msg.header.stamp) + " is not after message " +
                     std::to_string(index - 1) + "'s " + stamp_text(odometry_.back().stamp) +
                     ": the odometry's stamps must strictly increase");
  const auto& p = msg.pose.pose;
  if (!std::isfinite(p.position.x) || !std::isfinite(p.position.y) || !std::isfinite(p.position.z) ||
      !is_valid_rotation(p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w))
    throw InputError(where + ": the pose is not a rigid transform (non-finite position or orientation not a unit "
                     "quaternion)");
  odometry_.push_back({msg.header.stamp, pose_from(p)});
}

void BagOpener::on_tf(const rosbag::MessageInstance& m, bool is_static) {
  std::size_t& counter = is_static ? tf_static_messages_ : tf_messages_;
  const std::string where = name_ + ":" + m.getTopic() + " message " + std::to_string(counter++);
  read_bytes(m, where);
  // A TransformStamped takes at least 76 bytes: refuse a corrupt count before ROS allocates for it.
  std::uint32_t count = 0;
  if (buffer_.size() >= 4) std::memcpy(&count, buffer_.data(), 4);
  if (buffer_.size() < 4 || count > (buffer_.size() - 4) / 76)
    throw InputError(where + ": corrupt tf2_msgs/TFMessage message (" + std::to_string(buffer_.size()) + " bytes)");
  tf2_msgs::TFMessage msg;
  try {
    msg = deserialize<tf2_msgs::TFMessage>(buffer_);
  } catch (const std::exception& e) {
    throw InputError(where + ": corrupt tf2_msgs/TFMessage message: " + one_line(e.what()));
  }
  for (geometry_msgs::TransformStamped& t : msg.transforms) {
    t.header.frame_id = frame_id(t.header.frame_id);
    t.child_frame_id = frame_id(t.child_frame_id);
    const auto& tr = t.transform;
    if (t.header.frame_id.empty() || t.child_frame_id.empty() || t.header.frame_id == t.child_frame_id)
      throw InputError(where + ": a transform from '" + printable(t.child_frame_id) + "' to '" +
                       printable(t.header.frame_id) + "' (frames must be named and differ)");
    if (!std::isfinite(tr.translation.x) || !std::isfinite(tr.translation.y) || !std::isfinite(tr.translation.z) ||
        !is_valid_rotation(tr.rotation.x, tr.rotation.y, tr.rotation.z, tr.rotation.w))
      throw InputError(where + ": the transform from '" + printable(t.child_frame_id) + "' to '" +
                       printable(t.header.frame_id) + "' is not rigid (non-finite translation or rotation not a "
                       "unit quaternion)");
    tf_.push_back({std::move(t), is_static});
  }
}

void BagOpener::index(const rosbag::Bag& bag) {
  const bool poses = !odometry_topic_.empty() || !config_.tf_fixed_frame.empty();
  std::vector<std::string> topics{topic_};
  if (!odometry_topic_.empty()) topics.push_back(odometry_topic_);
  if (poses && topics_.count(kTfStaticTopic)) topics.push_back(kTfStaticTopic);
  if (!config_.tf_fixed_frame.empty() && topics_.count(kTfTopic)) topics.push_back(kTfTopic);
  rosbag::View view(bag, rosbag::TopicQuery(topics));
  for (const rosbag::MessageInstance& m : view) {
    const std::string& topic = m.getTopic();
    if (topic == topic_) on_cloud(m);
    else if (topic == odometry_topic_) on_odometry(m);
    else if (topic == kTfStaticTopic) on_tf(m, true);
    else if (topic == kTfTopic) on_tf(m, false);
  }
}

double BagOpener::scan_period() const {
  if (stamps_.size() < 2) return 0.1;  // one scan: 10 Hz, as for a sequence without times
  std::vector<std::int64_t> steps;
  for (std::size_t i = 1; i < stamps_.size(); ++i) steps.push_back(nanoseconds_between(stamps_[i - 1], stamps_[i]));
  std::nth_element(steps.begin(), steps.begin() + steps.size() / 2, steps.end());
  return static_cast<double>(steps[steps.size() / 2]) * 1e-9;
}

PoseList BagOpener::poses_from_odometry() const {
  if (odometry_.empty()) fail("no messages on the odometry topic " + odometry_topic_);
  // The odometry gives the pose of its child frame; the scans may be in another frame that
  // /tf_static links to it (base_link -> velodyne).
  std::map<std::string, Pose> child_from_cloud;
  {
    tf2::BufferCore statics;
    for (const TfTransform& t : tf_)
      if (t.is_static) statics.setTransform(t.t, "bag", true);
    for (const std::string& frame : frames_) {
      if (child_from_cloud.count(frame)) continue;
      if (frame == odometry_child_) {
        child_from_cloud[frame] = Pose::Identity();
        continue;
      }
      try {
        child_from_cloud[frame] = pose_from(statics.lookupTransform(odometry_child_, frame, ros::Time(0)).transform);
      } catch (const tf2::TransformException& e) {
        fail("the odometry " + odometry_topic_ + " gives the pose of frame '" + printable(odometry_child_) +
             "' but the scans are in frame '" + printable(frame) + "', and " + kTfStaticTopic +
             " has no transform between them (" + one_line(e.what()) + ")");
      }
    }
  }
  const std::int64_t half_period = std::llround(0.5 * scan_period() * 1e9);
  const ros::Time first = odometry_.front().stamp, last = odometry_.back().stamp;
  PoseList poses;
  poses.reserve(stamps_.size());
  for (std::size_t f = 0; f < stamps_.size(); ++f) {
    const ros::Time& t = stamps_[f];
    if (nanoseconds_between(first, t) < -half_period || nanoseconds_between(last, t) > half_period)
      fail(scan_text(f) + " is outside the span of the odometry " + odometry_topic_ + ", [" + stamp_text(first) +
           ", " + stamp_text(last) + "], by more than half a scan period (" + seconds_text(half_period * 1e-9) +
           " s)");
    // The odometry at t: linear in the translation, slerp in the rotation between the messages
    // around t; within half a scan period beyond the first or last message, that message's pose.
    const auto after = std::upper_bound(odometry_.begin(), odometry_.end(), t,
                                        [](const ros::Time& a, const OdometryMessage& b) { return a < b.stamp; });
    Pose T;
    if (after == odometry_.begin()) {
      T = after->pose;
    } else if (after == odometry_.end()) {
      T = odometry_.back().pose;
    } else {
      const OdometryMessage& a = *(after - 1);
      const OdometryMessage& b = *after;
      if (a.stamp == t) {
        T = a.pose;
      } else {
        const double s = static_cast<double>(nanoseconds_between(a.stamp, t)) /
                         static_cast<double>(nanoseconds_between(a.stamp, b.stamp));
        const Eigen::Quaterniond qa(a.pose.linear()), qb(b.pose.linear());
        T = Pose::Identity();
        T.linear() = qa.slerp(s, qb).normalized().toRotationMatrix();
        T.translation() = (1.0 - s) * a.pose.translation() + s * b.pose.translation();
      }
    }
    poses.push_back(T * child_from_cloud.at(frames_[f]));
  }
  return poses;
}

PoseList BagOpener::poses_from_tf() const {
  const std::string fixed = frame_id(config_.tf_fixed_frame);
  if (tf_.empty())
    fail(std::string("no transforms on ") + kTfTopic + " or " + kTfStaticTopic + " (the poses in tf_fixed_frame '" +
         printable(fixed) + "' come from them)");
  // Keep every transform of the bag: the cache spans all stamps (tf2 drops data older than its
  // cache time, 10 s by default).
  ros::Time lo = stamps_.front(), hi = stamps_.back();
  for (const TfTransform& t : tf_)
    if (!t.is_static) {
      lo = std::min(lo, t.t.header.stamp);
      hi = std::max(hi, t.t.header.stamp);
    }
  const double span = std::min(static_cast<double>(nanoseconds_between(lo, hi)) * 1e-9 + 60.0, 2.0e9);
  tf2::BufferCore core{ros::Duration(span)};
  for (const TfTransform& t : tf_) core.setTransform(t.t, "bag", t.is_static);
  PoseList poses;
  poses.reserve(stamps_.size());
  for (std::size_t f = 0; f < stamps_.size(); ++f) {
    try {
      poses.push_back(pose_from(core.lookupTransform(fixed, frames_[f], stamps_[f]).transform));
    } catch (const tf2::TransformException& e) {
      fail(scan_text(f) + ": no transform from the scan's frame '" + printable(frames_[f]) + "' to the fixed frame '" +
           printable(fixed) + "' in the bag's " + kTfTopic + " and " + kTfStaticTopic + ": " + one_line(e.what()));
    }
  }
  return poses;
}

SourceDescription BagOpener::open() {
  if (config_.topic.empty()) throw ConfigError("bag source " + name_ + ": no topic given (the PointCloud2 topic)");
  if (!config_.odometry_topic.empty() && !config_.tf_fixed_frame.empty())
    throw ConfigError("bag source " + name_ + ": odometry_topic and tf_fixed_frame both give the poses: choose one");
  {
    const std::string& u = config_.time_unit;
    if (u != "auto" && u != "s" && u != "ms" && u != "us" && u != "ns")
      throw ConfigError("bag source " + name_ + ": time_unit '" + printable(u) + "' is not one of: auto s ms us ns");
    options_.time_unit = u;
  }
  if (!config_.tf_fixed_frame.empty() && frame_id(config_.tf_fixed_frame).empty())
    throw ConfigError("bag source " + name_ + ": tf_fixed_frame '" + printable(config_.tf_fixed_frame) +
                      "' names no frame");
  io::require_regular_file(path_);

  auto bag = std::make_unique<rosbag::Bag>();
  try {
    bag->open(path_.string(), rosbag::bagmode::Read);
  } catch (const rosbag::BagUnindexedException&) {
    fail("not a readable ROS 1 bag: it has no index (a recording cut short or still being written; "
         "'rosbag reindex' may repair it)");
  } catch (const std::exception& e) {
    // Say which: a bag (its version line) cut short or damaged, or another kind of file.
    std::string start(13, '\0');
    {
      std::ifstream in(path_, std::ios::binary);
      in.read(start.data(), static_cast<std::streamsize>(start.size()));
      start.resize(static_cast<std::size_t>(std::max<std::streamsize>(in.gcount(), 0)));
    }
    const std::string magic = "#ROSBAG V";
    if (start.empty()) fail("not a readable ROS 1 bag: the file is empty");
    if (start.rfind(magic, 0) == 0 || magic.rfind(start, 0) == 0)
      fail("not a readable ROS 1 bag: truncated or corrupt (" + one_line(e.what()) + ")");
    fail("not a readable ROS 1 bag: not a bag (it does not start with '#ROSBAG V'; " + one_line(e.what()) + ")");
  }

  try {
    {
      rosbag::View all(*bag);
      for (const rosbag::ConnectionInfo* c : all.getConnections()) {
        TopicInfo& info = topics_[c->topic];
        info.datatypes.insert(c->datatype);
        info.md5sums.insert(c->md5sum);
      }
    }
    topic_ = resolve(config_.topic);
    if (topic_.empty()) fail("no topic " + printable(config_.topic) + " (" + topic_list() + ")");
    check_type(topic_, ros::message_traits::DataType<sensor_msgs::PointCloud2>::value(),
               ros::message_traits::MD5Sum<sensor_msgs::PointCloud2>::value(), "the scans");
    if (!config_.odometry_topic.empty()) {
      odometry_topic_ = resolve(config_.odometry_topic);
      if (odometry_topic_.empty())
        fail("no odometry topic " + printable(config_.odometry_topic) + " (" + topic_list() + ")");
      check_type(odometry_topic_, ros::message_traits::DataType<nav_msgs::Odometry>::value(),
                 ros::message_traits::MD5Sum<nav_msgs::Odometry>::value(), "the odometry");
    }
    if (!odometry_topic_.empty() || !config_.tf_fixed_frame.empty())
      for (const char* tf_topic : {kTfTopic, kTfStaticTopic})
        if (topics_.count(tf_topic))
          check_type(tf_topic, ros::message_traits::DataType<tf2_msgs::TFMessage>::value(),
                     ros::message_traits::MD5Sum<tf2_msgs::TFMessage>::value(), "transforms");
    index(*bag);
  } catch (const Error&) {
    throw;
  } catch (const std::exception& e) {  // rosbag's and ros::serialization's
    fail("cannot read the bag: " + one_line(e.what()));
  }
  if (messages_.empty()) fail("no messages on the topic " + topic_);

  SourceDescription d;
  d.sequence = path_.stem().string();
  d.location = path_;
  d.frames = messages_.size();
  d.times.reserve(stamps_.size());
  for (const ros::Time& t : stamps_) d.times.push_back(static_cast<double>(nanoseconds_between(stamps_[0], t)) / 1e9);
  d.times_origin = name_ + ":" + topic_;
  if (!odometry_topic_.empty()) {
    d.poses = poses_from_odometry();
    d.poses_origin = name_ + ":" + odometry_topic_;
  } else if (!config_.tf_fixed_frame.empty()) {
    d.poses = poses_from_tf();
    d.poses_origin = name_ + ":" + kTfTopic;
  }
  d.has_point_times = any_point_times_;
  d.empty_frames = empty_;
  d.reader = std::make_shared<BagScanReader>(std::move(bag), std::move(messages_), name_, topic_, options_);
  return d;
}

// ---------------------------------------------------------------------------------------------
// Writing

geometry_msgs::Transform transform_of(const Pose& T) {
  geometry_msgs::Transform t;
  // Normalized: a pose read from a KITTI text file is orthonormal to 1e-4 only, a message's
  // quaternion must be a unit one.
  const Eigen::Quaterniond q = Eigen::Quaterniond(T.linear()).normalized();
  t.translation.x = T.translation().x();
  t.translation.y = T.translation().y();
  t.translation.z = T.translation().z();
  t.rotation.x = q.x();
  t.rotation.y = q.y();
  t.rotation.z = q.z();
  t.rotation.w = q.w();
  return t;
}

}  // namespace

SourceDescription open_bag_source(const fs::path& bag, const BagSourceConfig& config) {
  return BagOpener(bag, config).open();
}

void write_bag(const fs::path& bag, const KittiSequence& seq, const BagWriteConfig& config) {
  const std::string where = "write_bag " + bag.string();
  const std::string frame = frame_id(config.frame_id), odom_frame = frame_id(config.odometry_frame);
  if (config.topic.empty()) throw ConfigError(where + ": no topic for the scans");
  if (frame.empty()) throw ConfigError(where + ": no frame_id for the scans");
  const bool poses = seq.has_poses();
  const bool odometry = poses && !config.odometry_topic.empty();
  const bool tf = poses && config.tf;
  if (odometry || tf) {
    if (odom_frame.empty()) throw ConfigError(where + ": no odometry_frame for the poses");
    if (odom_frame == frame)
      throw ConfigError(where + ": odometry_frame and frame_id are both '" + printable(frame) + "'");
  }
  if (odometry && config.odometry_topic == config.topic)
    throw ConfigError(where + ": the scans and the odometry are both on " + printable(config.topic));
  if (config.topic == kTfTopic || (odometry && config.odometry_topic == kTfTopic))
    throw ConfigError(where + ": " + kTfTopic + " is for transforms");
  if (!std::isfinite(config.start_time_s) || config.start_time_s < 0 || config.start_time_s >= 4.0e9)
    throw ConfigError(where + ": start_time_s " + seconds_text(config.start_time_s) +
                      " is not a ROS time (0 to 4e9 s)");

  // Stamps in integer nanoseconds: start_time_s + time(frame) in double would keep only about
  // 0.2 microseconds at 1e9 s.
  const double start_whole = std::floor(config.start_time_s);
  const std::int64_t start_ns = static_cast<std::int64_t>(start_whole) * 1000000000 +
                                std::llround((config.start_time_s - start_whole) * 1e9);
  const std::vector<std::size_t>& frames = seq.frames();
  std::vector<ros::Time> stamps;
  stamps.reserve(frames.size());
  for (std::size_t k = 0; k < frames.size(); ++k) {
    const double t = seq.time(frames[k]);
    if (!std::isfinite(t) || std::fabs(t) > 4.0e9)
      throw InputError(seq.times_path().string() + ": the time of frame " + std::to_string(frames[k]) + " (" +
                       seconds_text(t) + " s) is not a usable time");
    const std::int64_t ns = start_ns + std::llround(t * 1e9);
    if (ns < 1 || ns >= static_cast<std::int64_t>(4294967295) * 1000000000)
      throw ConfigError(where + ": start_time_s " + seconds_text(config.start_time_s) + " + the time of frame " +
                        std::to_string(frames[k]) + " (" + seconds_text(t) + " s) is not a ROS time");
    ros::Time stamp;
    stamp.fromNSec(static_cast<std::uint64_t>(ns));
    if (!stamps.empty() && !(stamp > stamps.back()))
      throw InputError(seq.times_path().string() + ": the time of frame " + std::to_string(frames[k]) + " (" +
                       seconds_text(t) + " s) is not after the frame before's (to the nanosecond): a bag's stamps "
                       "must increase");
    stamps.push_back(stamp);
  }

  if (bag.has_parent_path()) {
    std::error_code ec;
    fs::create_directories(bag.parent_path(), ec);
    if (ec) throw OutputError(bag.parent_path().string() + ": cannot create folder: " + ec.message());
  }
  const fs::path tmp = temporary_path_for(bag);
  auto out = std::make_unique<rosbag::Bag>();
  // On an error: close the temporary (rosbag writes its index when it closes; if that fails too,
  // the Bag is left open rather than let its destructor throw) and remove it.
  auto abandon = [&] {
    try {
      out->close();
    } catch (...) {
      (void)out.release();
    }
    std::error_code rm;
    fs::remove(tmp, rm);
  };
  try {
    out->open(tmp.string(), rosbag::bagmode::Write);
    out->setCompression(rosbag::compression::Uncompressed);
    for (std::size_t k = 0; k < frames.size(); ++k) {
      const std::size_t f = frames[k];
      const Scan scan = seq.read_scan(f, false);
      EncodedPointCloud2 enc = encode_point_cloud2(scan.points, scan.point_times);
      sensor_msgs::PointCloud2 cloud;
      cloud.header.seq = static_cast<std::uint32_t>(k);
      cloud.header.stamp = stamps[k];
      cloud.header.frame_id = frame;
      cloud.height = 1;
      cloud.width = static_cast<std::uint32_t>(scan.points.size());
      for (const PointField2& pf : enc.fields) {
        sensor_msgs::PointField field;
        field.name = pf.name;
        field.offset = pf.offset;
        field.datatype = pf.datatype;
        field.count = pf.count;
        cloud.fields.push_back(std::move(field));
      }
      cloud.is_bigendian = false;
      cloud.point_step = enc.point_step;
      cloud.row_step = enc.point_step * cloud.width;
      cloud.data = std::move(enc.data);
      cloud.is_dense = true;  // read_scan dropped the non-finite returns
      out->write(config.topic, stamps[k], cloud);
      if (!odometry && !tf) continue;
      const Pose T = seq.pose_velo(f);
      if (odometry) {
        nav_msgs::Odometry odom;
        odom.header.seq = static_cast<std::uint32_t>(k);
        odom.header.stamp = stamps[k];
        odom.header.frame_id = odom_frame;
        odom.child_frame_id = frame;
        const geometry_msgs::Transform t = transform_of(T);
        odom.pose.pose.position.x = t.translation.x;
        odom.pose.pose.position.y = t.translation.y;
        odom.pose.pose.position.z = t.translation.z;
        odom.pose.pose.orientation = t.rotation;
        out->write(config.odometry_topic, stamps[k], odom);
      }
      if (tf) {
        tf2_msgs::TFMessage msg;
        geometry_msgs::TransformStamped ts;
        ts.header.seq = static_cast<std::uint32_t>(k);
        ts.header.stamp = stamps[k];
        ts.header.frame_id = odom_frame;
        ts.child_frame_id = frame;
        ts.transform = transform_of(T);
        msg.transforms.push_back(ts);
        out->write(kTfTopic, stamps[k], msg);
      }
    }
    out->close();
  } catch (const Error&) {
    abandon();
    throw;
  } catch (const std::exception& e) {  // rosbag's (disk full, no permission) and the like
    abandon();
    const std::string hint = write_failure_hint(bag);
    throw OutputError(bag.string() + ": cannot write the bag: " + one_line(e.what()) +
                      (hint.empty() ? "" : " (" + hint + ")"));
  }
  rename_into_place(tmp, bag, "bag");
}

}  // namespace segmap::io
