"""A ROS 2 bag (MCAP, CDR) written in the tests: a pedestrian's geometry_msgs/PoseStamped, a
vehicle's nav_msgs/Odometry, an unrelated std_msgs/String topic, and the topic map for it."""

from __future__ import annotations

import json
import math
from pathlib import Path

from mcap_ros2.writer import Writer

SEP = "=" * 80
HEADER = f"""{SEP}
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
"""
POINT_QUAT = f"""{SEP}
MSG: geometry_msgs/Pose
Point position
Quaternion orientation
{SEP}
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
{SEP}
MSG: geometry_msgs/Quaternion
float64 x 0
float64 y 0
float64 z 0
float64 w 1
"""
POSE_STAMPED = "std_msgs/Header header\ngeometry_msgs/Pose pose\n" + HEADER + POINT_QUAT
ODOMETRY = f"""std_msgs/Header header
string child_frame_id
geometry_msgs/PoseWithCovariance pose
geometry_msgs/TwistWithCovariance twist
{HEADER}{SEP}
MSG: geometry_msgs/PoseWithCovariance
Pose pose
float64[36] covariance
{POINT_QUAT}{SEP}
MSG: geometry_msgs/TwistWithCovariance
Twist twist
float64[36] covariance
{SEP}
MSG: geometry_msgs/Twist
Vector3 linear
Vector3 angular
{SEP}
MSG: geometry_msgs/Vector3
float64 x
float64 y
float64 z
"""

SCENE = {"session_id": "lab-ros2", "participant_id": "p90", "condition": "ros2",
         "crosswalk": {"origin_xy": [10.0, 5.0], "road_heading_rad": math.pi / 2,
                       "width_m": 3.0},
         "road": {"lanes": 2, "lane_width_m": 3.5, "one_way": True}, "decision_zone_m": 3.0}
T0_NS = 1_700_000_000_000_000_000
TOPIC_MAP = """# which topics of the lab's ROS 2 bag feed which streams of the log contract
scene:
  file: "{stem}.scene.json"
streams:
  pedestrians:
    - topic: /ped/pose
      time: header.stamp
      fields:
        pedestrian_id: {value: ped1}
        x: pose.position.x
        y: pose.position.y
  vehicles:
    topic: /av/odom
    fields:
      vehicle_id: child_frame_id
      x: pose.pose.position.x
      y: pose.pose.position.y
      speed_mps: {norm: [twist.twist.linear.x, twist.twist.linear.y]}
"""


def _stamp(t_ns: int) -> dict[str, int]:
    return {"sec": t_ns // 1_000_000_000, "nanosec": t_ns % 1_000_000_000}


def write_bag(path: Path, seconds: float = 4.0, ped_hz: float = 30.0) -> dict[str, list]:
    """Write the bag and ``{stem}.scene.json`` beside it; return what was written (world
    frame): ``{"ped": [(t_s, x, y)], "av": [(t_s, x, y, speed)]}``."""
    truth: dict[str, list] = {"ped": [], "av": []}
    with open(path, "wb") as fh:
        w = Writer(fh)
        pose = w.register_msgdef("geometry_msgs/msg/PoseStamped", POSE_STAMPED)
        odom = w.register_msgdef("nav_msgs/msg/Odometry", ODOMETRY)
        text = w.register_msgdef("std_msgs/msg/String", "string data\n")
        w.write_message("/rosout_like", text, {"data": "hello"}, log_time=T0_NS)
        for k in range(int(seconds * ped_hz)):
            t_ns = T0_NS + round(k * 1e9 / ped_hz)
            x, y = 10.0 + 0.1 * k / ped_hz, 9.0 - 1.2 * k / ped_hz
            truth["ped"].append((k / ped_hz, x, y))
            # logged 5 ms after the stamp: the map takes the header stamp
            w.write_message("/ped/pose", pose, {
                "header": {"stamp": _stamp(t_ns), "frame_id": "map"},
                "pose": {"position": {"x": x, "y": y, "z": 0.0},
                         "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}}},
                log_time=t_ns + 5_000_000)
        for k in range(int(seconds * 10)):
            t_ns = T0_NS + k * 100_000_000
            vy = 8.0
            x, y = 11.75, -20.0 + vy * k / 10
            truth["av"].append((k / 10, x, y, vy))
            w.write_message("/av/odom", odom, {
                "header": {"stamp": _stamp(t_ns), "frame_id": "map"}, "child_frame_id": "av1",
                "pose": {"pose": {"position": {"x": x, "y": y, "z": 0.0},
                                  "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
                         "covariance": [0.0] * 36},
                "twist": {"twist": {"linear": {"x": 0.0, "y": vy, "z": 0.0},
                                    "angular": {"x": 0.0, "y": 0.0, "z": 0.0}},
                          "covariance": [0.0] * 36}}, log_time=t_ns)
        w.finish()
    path.with_name(f"{path.stem}.scene.json").write_text(json.dumps(SCENE), encoding="utf-8")
    return truth
