<?xml version="1.0"?>
<!-- segmap_node (docs/ros.md): SegMap's online system on a live LiDAR, or on a bag played with its clock.

     ROS_PACKAGE_PATH=<build>/ros:$ROS_PACKAGE_PATH roslaunch segmap_ros segmap.launch bag:=/data/drive.bag rviz:=true

     Every argument below but the last four is a parameter of the node. `bag` (empty: none) plays a bag with
     rosbag play and its clock option after bag_delay seconds, at bag_rate, with /use_sim_time on; rviz opens
     rviz/segmap.rviz. -->
<launch>
  <!-- segmap-localize's config format (configs/localize/*.yaml; the node always runs mode online). -->
  <arg name="config" default="$(find segmap_ros)/config/kitti.yaml"/>
  <arg name="set" default=""/>               <!-- key=value overrides separated by spaces, like segmap-localize's set flags -->
  <arg name="model" default=""/>             <!-- TorchScript model of segmap-train (empty: the eigenvalue descriptor) -->
  <arg name="cloud_topic" default="/points"/>
  <arg name="odometry" default="topic"/>     <!-- topic, tf or lidar -->
  <arg name="odometry_topic" default="/odom"/>
  <arg name="map_frame" default="map"/>
  <arg name="odom_frame" default="odom"/>
  <arg name="map_file" default="$(optenv HOME /tmp)/segmap.map"/>
  <arg name="map_points" default="false"/>
  <arg name="save_map_on_exit" default="false"/>
  <arg name="final_path_csv" default=""/>
  <arg name="final_closures_csv" default=""/>
  <arg name="queue_size" default="10"/>
  <arg name="deskew" default="auto"/>
  <arg name="bag" default=""/>
  <arg name="bag_rate" default="1.0"/>
  <arg name="bag_delay" default="3"/>
  <arg name="rviz" default="false"/>

  <param name="/use_sim_time" value="true" if="$(eval arg('bag') != '')"/>

  <node pkg="segmap_ros" type="segmap_node" name="segmap_node" output="screen" required="true">
    <param name="config" value="$(arg config)"/>
    <param name="set" value="$(arg set)"/>
    <param name="model" value="$(arg model)"/>
    <param name="cloud_topic" value="$(arg cloud_topic)"/>
    <param name="odometry" value="$(arg odometry)"/>
    <param name="odometry_topic" value="$(arg odometry_topic)"/>
    <param name="map_frame" value="$(arg map_frame)"/>
    <param name="odom_frame" value="$(arg odom_frame)"/>
    <param name="map_file" value="$(arg map_file)"/>
    <param name="map_points" value="$(arg map_points)"/>
    <param name="save_map_on_exit" value="$(arg save_map_on_exit)"/>
    <param name="final_path_csv" value="$(arg final_path_csv)"/>
    <param name="final_closures_csv" value="$(arg final_closures_csv)"/>
    <param name="queue_size" value="$(arg queue_size)"/>
    <param name="deskew" value="$(arg deskew)"/>
  </node>

  <node pkg="rosbag" type="play" name="segmap_bag_player" output="screen" if="$(eval arg('bag') != '')"
        args="--clock --delay $(arg bag_delay) --rate $(arg bag_rate) $(arg bag)"/>

  <node pkg="rviz" type="rviz" name="segmap_rviz" if="$(arg rviz)" args="-d $(find segmap_ros)/rviz/segmap.rviz"/>
</launch>
