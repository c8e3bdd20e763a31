#pragma once
// Motion compensation of a spinning LiDAR's scan (de-skewing).
//
// A spinning LiDAR measures one revolution over its period (0.1 s at KITTI's 10 Hz) while the
// vehicle moves, so the returns of one scan are taken from as many sensor poses. The convention
// of the project, KITTI's (and KISS-ICP's): the pose of a scan describes the instant the sensor
// faces forward (+x), the middle of the revolution; the laser turns clockwise seen from above,
// starting behind the vehicle. The time of a return, as a fraction of the revolution, is then
//
//   tau = 0.5 * (1 - atan2(y, x) / pi)     in [0, 1]: 0 behind (+y side), 0.25 left, 0.5 ahead, 0.75 right,
//
// in the sensor frame of the instant it was measured, and the sensor pose at tau is
// T * exp((tau - 0.5) * xi), T the scan's pose, xi = se3_log(M), M the sensor's motion over one
// revolution in its own frame (constant velocity over the revolution). De-skewing expresses every
// return in the frame of T: p' = exp((tau - 0.5) * xi) * p.

#include <vector>

#include "segmap/common/types.hpp"

namespace segmap::io {

/// The revolution fraction of every point from its azimuth (formula above). A point at the origin gets 0.5.
std::vector<float> revolution_times_from_azimuth(const PointCloud& points);

/// Moves every point into the frame of the scan's pose (formula above), `times[i]` the revolution
/// fraction of point i (values outside [0, 1] are used as they are: a sensor that reports times
/// relative to another instant). `revolution_motion` is M: the pose of the sensor at the end of
/// the revolution in the frame of its start (for scans one revolution apart, T_prev^-1 * T_cur).
/// The motion of every point is exact to within 1/4096 of the revolution's motion (the transforms
/// come from a table over tau); intensities are kept. Throws InputError when the sizes differ or
/// the motion is not finite.
void deskew_scan(PointCloud& points, const std::vector<float>& times, const Pose& revolution_motion);

/// The sensor's motion over one revolution, `revolution_s` long, from the poses of two scans
/// `dt_s` apart (T_a then T_b): the constant-velocity screw motion of T_a^-1 T_b scaled to one
/// revolution. Throws InputError when dt_s is not positive.
Pose revolution_motion(const Pose& T_a, const Pose& T_b, double dt_s, double revolution_s = 0.1);

}  // namespace segmap::io
