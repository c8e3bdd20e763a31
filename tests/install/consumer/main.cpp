// A program outside the tree that uses the installed segmap package.
#include <cstdio>

#include <segmap/io/kitti.hpp>
#include <segmap/io/semantic_classes.hpp>

int main() {
  const auto cls = segmap::segment_class_of(segmap::semantic_id::kBuilding);
  const segmap::Pose Tr = segmap::Pose::Identity();
  const auto T = segmap::io::velo_pose_from_cam0(segmap::Pose::Identity(), Tr);
  std::printf("frame %s, building=%s, identity=%d\n", segmap::io::frame_name(42).c_str(),
              segmap::segment_class_name(cls), T.matrix().isIdentity() ? 1 : 0);
  return 0;
}
