#pragma once
// KITTI odometry layout, read and written.
//
//   <root>/sequences/<seq>/velodyne/NNNNNN.bin   float32 x y z intensity per return
//   <root>/sequences/<seq>/labels/NNNNNN.label   SemanticKITTI uint32 per return (optional)
//   <root>/sequences/<seq>/calib.txt             P0..P3 and Tr (velodyne -> cam0); Tr alone is fine
//   <root>/sequences/<seq>/times.txt             seconds per frame (optional: 10 Hz assumed)
//   <root>/poses/<seq>.txt                       3x4 cam0 pose per frame (optional)
//
// Scans are read lazily. A scan's frame index is its file name, so an extract that
// holds only some frames is valid; a present frame without a pose line is an error.

#include <array>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "segmap/common/input_policy.hpp"
#include "segmap/common/types.hpp"
#include "segmap/io/scan_source.hpp"

namespace segmap::io {

namespace fs = std::filesystem;

/// segmap-simulate's files in a sequence folder: the run stamp (written first: generator version and
/// config, what a resumed run must match) and the completion marker (written last, removed when a
/// run starts). A stamp without the marker is a run that was killed or failed part way.
inline constexpr const char* kSimulateStampFile = ".segmap-simulate.yaml";
inline constexpr const char* kSimulateDoneFile = ".segmap-simulate.done";

/// What a KITTI sequence folder must satisfy (policy::Invariant), checked by KittiSequence::open before
/// any scan is read, except where a treatment is Counted.
using policy::Treatment;
inline constexpr policy::Invariant kKittiSequenceInvariants[] = {
    {"sequence.folder", "`sequences/<seq>/velodyne/` exists and holds at least one `NNNNNN.bin`", Treatment::Error,
     "no such folder|no NNNNNN.bin scans", "io::KittiSequence::open"},
    {"sequence.simulation_complete",
     "a `segmap-simulate` sequence has its completion marker (`accept_partial_simulation: true` opens it)",
     Treatment::Error, "segmap-simulate did not finish", "io::KittiSequence::open"},
    {"sequence.stamp_distortion", "a run stamp's `sensor.motion_distortion` is `true` or `false`", Treatment::Error,
     "expected true or false", "io::simulated_motion_distortion"},
};
inline constexpr policy::Invariant kScanInvariants[] = {
    {"scan.regular", "an entry named like a scan (`NNNNNN.bin`) is a regular file", Treatment::Error,
     "is not a regular file", "io::KittiSequence::open"},
    {"scan.size", "its size is a multiple of 16 bytes (float32 x y z intensity)", Treatment::Error,
     "is not a multiple of 16", "io::KittiSequence::open"},
    {"scan.nonempty", "it is not empty (0 bytes)", Treatment::Counted, "scan file(s) are empty",
     "io::KittiSequence::open (read as a scan without points; never scored as a localized query)"},
    {"scan.finite", "every return is finite (`drop_nonfinite: false`: an error)", Treatment::Counted,
     "non-finite returns dropped", "io::KittiSequence::read_scan (dropped with their labels)"},
    {"scan.plausible", "every return lies within 10 km of the sensor", Treatment::Counted, "returns beyond 10 km",
     "io::KittiSequence::read_scan (dropped with their labels)"},
    {"scan.some_finite", "at least one return is finite and within 10 km", Treatment::Counted, "have no finite return",
     "io::KittiSequence::read_scan (read as a scan without points; never scored as a localized query)"},
};
inline constexpr policy::Invariant kLabelInvariants[] = {
    {"labels.regular", "an entry named like a label file (`NNNNNN.label`) is a regular file", Treatment::Error,
     "is not a regular file", "io::KittiSequence::open"},
    {"labels.size", "its size is a multiple of 4 bytes (uint32 a return)", Treatment::Error, "is not a multiple of 4",
     "io::KittiSequence::open"},
    {"labels.count", "it has one label for each record of its scan", Treatment::Error, "labels for the",
     "io::KittiSequence::open"},
};
inline constexpr policy::Invariant kPosesInvariants[] = {
    {"poses.file", "a poses file given (`poses_file`) exists and is a regular file", Treatment::Error,
     "poses file not found", "io::KittiSequence::open"},
    {"poses.number", "every token is a number", Treatment::Error, "is not a number", "io::read_poses"},
    {"poses.twelve", "every line holds 12 numbers (a 3x4 pose)", Treatment::Error, "expected 12 numbers",
     "io::read_poses"},
    {"poses.finite", "every value is finite", Treatment::Error, "non-finite value", "io::read_poses"},
    {"poses.rigid",
     "every pose is a rigid transform (orthonormal to 1e-4, no reflection, translation at most 1e7 m)",
     Treatment::Error, "is not a rigid transform", "io::read_poses"},
    {"poses.count", "there is a pose for every scan", Treatment::Error, "poses but scan",
     "io::KittiSequence::open"},
};
inline constexpr policy::Invariant kTimesInvariants[] = {
    {"times.number", "every token is a number", Treatment::Error, "is not a number", "io::read_times"},
    {"times.one", "every line holds one finite time in seconds", Treatment::Error, "expected one finite time",
     "io::read_times"},
    {"times.increasing", "the times strictly increase", Treatment::Error, "times must increase", "io::read_times"},
    {"times.count", "there is a time for every scan", Treatment::Error, "lines but scan",
     "io::KittiSequence::open"},
};
inline constexpr policy::Invariant kCalibInvariants[] = {
    {"calib.regular", "`calib.txt` exists and is a regular file", Treatment::Error, "is not a regular file",
     "io::read_calibration"},
    {"calib.format", "every line is `KEY: numbers`", Treatment::Error, "expected 'KEY: 12 numbers'",
     "io::read_calibration"},
    {"calib.number", "every token after the key is a number", Treatment::Error, "is not a number",
     "io::read_calibration"},
    {"calib.twelve", "`Tr` and `P0`..`P3` hold 12 numbers", Treatment::Error, "needs 12 numbers",
     "io::read_calibration"},
    {"calib.finite", "their values are finite", Treatment::Error, "has a non-finite value", "io::read_calibration"},
    {"calib.rigid", "`Tr` is a rigid transform", Treatment::Error, "Tr is not a rigid transform",
     "io::read_calibration"},
    {"calib.tr", "there is a `Tr:` line", Treatment::Error, "no 'Tr:' line", "io::read_calibration"},
};

/// Options of the KITTI reader.
struct KittiReaderConfig {
  /// Poses file to use instead of <root>/poses/<seq>.txt, e.g. a drifting odometry
  /// (empty: the default file, if it exists).
  std::string poses_file;
  /// Drop NaN/infinite returns (counted in Scan::dropped_nonfinite). When false they are an error.
  bool drop_nonfinite = true;
  /// Open a sequence whose segmap-simulate run did not finish (its poses and times cover the whole
  /// drive, its scans only a part). When false that is an error.
  bool accept_partial_simulation = false;
  /// Whether the scans are already motion-compensated (see KittiSequence::needs_deskew).
  std::string motion_compensated = "auto";

  template <class V>
  void visit(V& v) {
    v.field("poses_file", poses_file,
            "Poses file to use instead of <root>/poses/<seq>.txt (empty: that default).");
    v.field("drop_nonfinite", drop_nonfinite,
            "Drop NaN/infinite returns with a warning; when false they are an error.");
    v.field("accept_partial_simulation", accept_partial_simulation,
            "Open a sequence whose segmap-simulate run was killed or failed part way (a run stamp without its "
            "completion marker); when false that is an error.");
    v.choice("motion_compensated", motion_compensated, {"auto", "yes", "no"},
             "Whether the scans are already motion-compensated, i.e. every return is in the sensor frame of the "
             "scan's pose. no: each return is in the sensor frame of the instant it was measured, and the "
             "programs that place scans with poses de-skew them first with the motion of those poses. auto: a "
             "segmap-simulate sequence (it has the run stamp .segmap-simulate.yaml) is compensated "
             "unless its stamp says sensor.motion_distortion: true; any other sequence is (KITTI odometry's scans "
             "are: its readme says the distortion was eliminated by compensating for the egomotion).");
  }
};

/// Calibration of one sequence. Only Tr is required.
struct Calibration {
  /// Velodyne -> cam0 (KITTI's Tr): p_cam0 = Tr * p_velo.
  Pose Tr = Pose::Identity();
  /// Camera projection matrices P0..P3, when the file has them.
  std::optional<std::array<Eigen::Matrix<double, 3, 4>, 4>> P;
};

/// One scan as read from disk.
struct Scan {
  std::size_t frame = 0;
  PointCloud points;
  /// One per point when the frame has a label file, else empty.
  std::vector<PointLabel> labels;
  /// Per-point time in seconds relative to the scan's time (RawScan::point_times), else empty.
  std::vector<float> point_times;
  /// Records in the .bin file, before dropping non-finite ones.
  std::size_t records_in_file = 0;
  /// Non-finite returns dropped, and the byte offset of the first one.
  std::size_t dropped_nonfinite = 0;
  std::uint64_t first_nonfinite_offset = 0;
  /// Finite returns dropped for lying beyond 10 km of the sensor (no LiDAR's).
  std::size_t dropped_far = 0;
};

/// Degenerate scans met in a sequence. The reader's policy (docs/architecture.md, "Bad input"): a
/// 0-byte scan and a scan without one finite return are read as empty scans, non-finite returns are
/// dropped; each kind is counted here so that the programs warn and write it into their summaries,
/// never pass it silently.
struct ScanProblems {
  std::size_t empty_files = 0;           ///< 0-byte .bin files in the sequence (counted at open)
  std::size_t all_nonfinite = 0;         ///< scans read with records but not one finite return
  std::size_t scans_with_nonfinite = 0;  ///< scans read with at least one non-finite return
  std::size_t nonfinite_points = 0;      ///< non-finite returns dropped from the scans read
  std::size_t scans_with_far = 0;        ///< scans read with at least one return beyond 10 km
  std::size_t far_points = 0;            ///< returns beyond 10 km dropped from the scans read
  std::string first_empty, first_all_nonfinite, first_nonfinite, first_far;  ///< the first file of each kind
  bool any() const { return empty_files + all_nonfinite + scans_with_nonfinite + scans_with_far > 0; }
  /// One warning line per kind that occurred, naming a file.
  std::vector<std::string> messages() const;
  /// "scan_problems: {empty_files: N, all_nonfinite_scans: N, scans_with_nonfinite: N, nonfinite_points: N,
  /// scans_with_far_returns: N, far_returns: N}\n"
  std::string yaml() const;
};

Calibration read_calibration(const fs::path& calib_txt);
/// 3x4 row-major pose per line (12 numbers), as in KITTI's poses/XX.txt.
PoseList read_poses(const fs::path& poses_txt);
std::vector<double> read_times(const fs::path& times_txt);
/// Raw records of a velodyne .bin (nothing dropped). Throws on a size not a multiple of 16.
PointCloud read_velodyne_bin(const fs::path& bin);
std::vector<PointLabel> read_labels(const fs::path& label_file);

/// T_w_velo = inv(Tr) * P * Tr for the cam0 pose P.
Pose velo_pose_from_cam0(const Pose& P_cam0, const Pose& Tr);
/// The inverse mapping: P = Tr * T_w_velo * inv(Tr).
Pose cam0_pose_from_velo(const Pose& T_w_velo, const Pose& Tr);

/// A KITTI odometry sequence on disk.
class KittiSequence {
 public:
  /// Indexes the folder (file names and sizes only; no scan is read).
  /// Throws InputError on a missing folder, bad calib/poses/times, a truncated .bin,
  /// or a frame beyond the poses or times.
  static KittiSequence open(const fs::path& root, const std::string& sequence,
                            const KittiReaderConfig& config = {});
  /// A sequence from another source (io/scan_source.hpp): a folder of scan files, a bag. Its
  /// calibration is the identity, so pose_cam0 == pose_velo == the source's sensor pose. The
  /// config applies as for a KITTI folder: poses_file replaces the source's poses (a KITTI poses
  /// file, one line per frame), non-finite returns are dropped or refused, and motion_compensated
  /// auto means: compensated unless the scans carry per-point times (a driver's raw sweeps).
  /// Throws InputError naming the source on a poses or times list shorter than its frames.
  static KittiSequence from_source(SourceDescription source, const KittiReaderConfig& config = {});

  const std::string& sequence() const { return sequence_; }
  const fs::path& sequence_dir() const { return dir_; }
  /// A copy without poses (its scans, times and problem counts shared): a drive whose own poses are
  /// its odometry, not a ground truth.
  KittiSequence without_poses() const;
  /// Frame indices of the scans present, ascending.
  const std::vector<std::size_t>& frames() const { return frames_; }
  const Calibration& calibration() const { return calib_; }

  bool has_poses() const { return !poses_cam0_.empty(); }
  std::size_t num_poses() const { return poses_cam0_.size(); }
  const fs::path& poses_path() const { return poses_path_; }
  const PoseList& poses_cam0() const { return poses_cam0_; }
  /// cam0 pose of a frame (KITTI convention). Throws if there is none.
  const Pose& pose_cam0(std::size_t frame) const;
  /// Velodyne pose in the world: inv(Tr) * P_frame * Tr.
  Pose pose_velo(std::size_t frame) const;

  /// Where the times come from (times.txt, or what the source names).
  const fs::path& times_path() const { return times_path_; }
  /// True when times.txt exists; otherwise time(frame) = 0.1 * frame.
  bool has_times() const { return !times_.empty(); }
  double time(std::size_t frame) const;

  /// True when a labels/ folder with at least one file exists.
  bool has_labels() const { return has_labels_; }
  bool has_label_file(std::size_t frame) const;

  /// The scan's file, or for another source the name its reader gives the frame (for messages).
  fs::path scan_path(std::size_t frame) const;
  fs::path label_path(std::size_t frame) const;

  /// Reads one scan (and its labels when `with_labels` and the file exists), dropping
  /// non-finite returns (and their labels) as configured.
  Scan read_scan(std::size_t frame, bool with_labels = true) const;

  /// True when the scans are not motion-compensated (KittiReaderConfig::motion_compensated; auto: a
  /// segmap-simulate sequence whose run stamp says sensor.motion_distortion: true), so that a program
  /// that places a scan with a pose must de-skew it first (read_scan_deskewed). The convention is
  /// io/scan_deskew.hpp's: the pose of a scan is the sensor's when it faces forward, halfway
  /// through the revolution.
  bool needs_deskew() const { return needs_deskew_; }

  /// The sensor's motion over the revolution of `frame` (io::revolution_motion) from this
  /// sequence's velodyne poses: the central difference of the neighbouring frames' poses where both
  /// exist (with their poses and times), else the one-sided difference with the one that does; one
  /// scan a revolution, so the revolution lasts their mean time step. The identity for a sequence of
  /// a single pose. Throws InputError without poses, beyond them, or when the times do not increase.
  Pose revolution_motion(std::size_t frame) const;
  /// The scan period at `frame`: the mean time step of the frames revolution_motion uses (0.1 s
  /// for a sequence of a single frame).
  double revolution_period(std::size_t frame) const;

  /// read_scan, then, when needs_deskew(), every point moved into the sensor frame of the scan's pose
  /// (io::deskew_scan) with revolution_motion(frame): for scans placed with this sequence's poses.
  /// A point's revolution fraction comes from its azimuth, or, when the scan has per-point times,
  /// from them: 0.5 + t / T, t relative to the scan's time (the instant of its pose, the middle of
  /// the revolution in the azimuth convention) and T the scan period (the mean time step of the
  /// neighbouring frames, as in revolution_motion). A driver that stamps the end of its sweep gives
  /// times in [-T, 0], fractions in [-0.5, 0.5]: the returns are moved from where the sensor was.
  Scan read_scan_deskewed(std::size_t frame, bool with_labels = true) const;
  /// The same with the motion given, e.g. another sequence's revolution_motion(frame) when the scans are
  /// placed with that sequence's poses (an odometry); when !needs_deskew() the motion is not used.
  Scan read_scan_deskewed(std::size_t frame, const Pose& revolution_motion, bool with_labels = true) const;

  /// What read_scan has met so far in this sequence (and its copies), and the 0-byte files.
  ScanProblems scan_problems() const;

 private:
  KittiSequence() = default;
  struct ProblemCounter;
  std::shared_ptr<ProblemCounter> problems_;
  std::shared_ptr<const ScanReader> reader_;  ///< set for a sequence from another source
  std::string sequence_;
  fs::path dir_;
  fs::path poses_path_;
  fs::path times_path_;
  KittiReaderConfig config_;
  std::vector<std::size_t> frames_;
  Calibration calib_;
  PoseList poses_cam0_;
  std::vector<double> times_;
  bool has_labels_ = false;
  bool needs_deskew_ = false;
};

/// sensor.motion_distortion of a segmap-simulate run stamp (kSimulateStampFile), or nullopt when the
/// stamp has no such key (stamps of generators before 2.0, which simulated no distortion). Reads the
/// stamp's own layout (a top-level 'sensor:' section, its keys indented by two spaces) without a YAML
/// library; throws InputError naming the file and line on a value that is not true or false.
std::optional<bool> simulated_motion_distortion(const fs::path& stamp);

/// Writes a sequence in the KITTI layout; every file is written atomically.
class KittiWriter {
 public:
  KittiWriter(const fs::path& root, const std::string& sequence);
  const fs::path& sequence_dir() const { return dir_; }
  void write_calibration(const Calibration& calib) const;
  void write_scan(std::size_t frame, const PointCloud& points) const;
  void write_labels(std::size_t frame, const std::vector<PointLabel>& labels) const;
  void write_times(const std::vector<double>& times) const;
  /// Writes <root>/poses/<seq>.txt (cam0 convention).
  void write_poses(const PoseList& poses_cam0) const;

 private:
  fs::path root_, dir_;
  std::string sequence_;
};

/// KITTI poses text: 12 numbers per line, enough digits to round-trip doubles.
std::string format_poses(const PoseList& poses);
void write_poses_file(const fs::path& path, const PoseList& poses);
/// "000042"
std::string frame_name(std::size_t frame);

}  // namespace segmap::io
