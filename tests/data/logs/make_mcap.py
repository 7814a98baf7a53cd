"""Write the ROS 2 bag fixture `ros2.mcap` with an independent writer (the `mcap` and `mcap-ros2-support`
Python packages), and `ros2_expected.csv`, the canonical CSV that swarmlens must decode it to, computed
here from the same numbers.

    python3 -m venv /tmp/mcapenv && /tmp/mcapenv/bin/pip install mcap mcap-ros2-support
    /tmp/mcapenv/bin/python tests/data/logs/make_mcap.py

The bag holds two robots:
- /robot1/pose (geometry_msgs/msg/PoseStamped, 10 Hz) and /robot1/cmd_vel (geometry_msgs/msg/Twist,
  timed by log time); the pose at t = 100.4 s is published twice with the same stamp (the second copy must
  be dropped and reported);
- /robot2/odom (nav_msgs/msg/Odometry; its twist must be ignored) with a 0.7 s gap, and /robot2/cmd_vel
  (geometry_msgs/msg/TwistStamped, timed by its header stamp, logged 20 ms later) with a sideways
  component, which makes the whole log's commands holonomic: body-frame (vx, vy) rotated into the world
  frame by the heading of each pose sample.
"""

import math
from pathlib import Path

from mcap_ros2.writer import Writer

HERE = Path(__file__).resolve().parent
SEP = "=" * 80 + "\n"

TIME = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
HEADER = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
POINT = "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n"
QUAT = "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"
POSE = "MSG: geometry_msgs/Pose\nPoint position\nQuaternion orientation\n"
VEC3 = "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
TWIST = "MSG: geometry_msgs/Twist\nVector3 linear\nVector3 angular\n"
POSE_COV = "MSG: geometry_msgs/PoseWithCovariance\nPose pose\nfloat64[36] covariance\n"
TWIST_COV = "MSG: geometry_msgs/TwistWithCovariance\nTwist twist\nfloat64[36] covariance\n"


def msgdef(top, *deps):
    return top + "".join(SEP + d for d in deps)


POSE_STAMPED_DEF = msgdef(
    "std_msgs/Header header\nPose pose\n", HEADER, TIME, POSE, POINT, QUAT
)
TWIST_DEF = msgdef("Vector3 linear\nVector3 angular\n", VEC3)
TWIST_STAMPED_DEF = msgdef(
    "std_msgs/Header header\nTwist twist\n", HEADER, TIME, TWIST, VEC3
)
ODOM_DEF = msgdef(
    "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
    "geometry_msgs/TwistWithCovariance twist\n",
    HEADER, TIME, POSE_COV, POSE, POINT, QUAT, TWIST_COV, TWIST, VEC3,
)


def stamp(ns):
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def seconds(ns):
    # the same formula as the Rust reader: whole seconds plus nanoseconds times 1e-9
    return float(ns // 1_000_000_000) + float(ns % 1_000_000_000) * 1e-9


def quat(yaw):
    return {"x": 0.0, "y": 0.0, "z": math.sin(yaw / 2.0), "w": math.cos(yaw / 2.0)}


def yaw_of(q):
    return math.atan2(2.0 * (q["w"] * q["z"] + q["x"] * q["y"]),
                      1.0 - 2.0 * (q["y"] ** 2 + q["z"] ** 2))


def vec(x, y, z):
    return {"x": x, "y": y, "z": z}


MS = 1_000_000
T0 = 100_000 * MS

# robot1: poses every 100 ms, moving along +x while turning; commands (v, vy, omega) at log times
r1_poses = [(T0 + 100 * MS * k, 0.1 * k, 0.05 * k, 0.3 * k) for k in range(10)]
r1_dup = (T0 + 400 * MS, 9.0, 9.0, 0.0)  # same stamp as k = 4, must be dropped
r1_cmds = [(T0 + 50 * MS, 0.5, 0.0, 0.2), (T0 + 450 * MS, 0.3, 0.0, -0.1)]

# robot2: odometry poses with a 0.7 s gap; stamped commands with a sideways component
r2_ks = [0, 1, 2, 3, 4, 5, 12, 13, 14]
r2_poses = [(T0 + 100 * MS * k + 3 * MS, 1.0 - 0.05 * k, 2.0, -0.4 * k) for k in r2_ks]
r2_cmds = [(T0 + 120 * MS, 0.2, 0.1, 0.0), (T0 + 530 * MS, 0.0, -0.25, 0.5)]


def main():
    rows = []
    with open(HERE / "ros2.mcap", "wb") as f:
        w = Writer(f)
        s_pose = w.register_msgdef("geometry_msgs/msg/PoseStamped", POSE_STAMPED_DEF)
        s_twist = w.register_msgdef("geometry_msgs/msg/Twist", TWIST_DEF)
        s_tws = w.register_msgdef("geometry_msgs/msg/TwistStamped", TWIST_STAMPED_DEF)
        s_odom = w.register_msgdef("nav_msgs/msg/Odometry", ODOM_DEF)
        events = []
        for ns, x, y, yaw in r1_poses + [r1_dup]:
            msg = {"header": {"stamp": stamp(ns), "frame_id": "map"},
                   "pose": {"position": vec(x, y, 0.0), "orientation": quat(yaw)}}
            events.append((ns, "/robot1/pose", s_pose, msg))
        for ns, vx, vy, wz in r1_cmds:
            events.append((ns, "/robot1/cmd_vel", s_twist,
                           {"linear": vec(vx, vy, 0.0), "angular": vec(0.0, 0.0, wz)}))
        for ns, x, y, yaw in r2_poses:
            msg = {"header": {"stamp": stamp(ns), "frame_id": "odom"}, "child_frame_id": "base_link",
                   "pose": {"pose": {"position": vec(x, y, 0.0), "orientation": quat(yaw)},
                            "covariance": [0.0] * 36},
                   "twist": {"twist": {"linear": vec(7.0, 7.0, 0.0), "angular": vec(0.0, 0.0, 7.0)},
                             "covariance": [0.0] * 36}}
            events.append((ns, "/robot2/odom", s_odom, msg))
        for ns, vx, vy, wz in r2_cmds:
            msg = {"header": {"stamp": stamp(ns), "frame_id": "base_link"},
                   "twist": {"linear": vec(vx, vy, 0.0), "angular": vec(0.0, 0.0, wz)}}
            events.append((ns + 20 * MS, "/robot2/cmd_vel", s_tws, msg))
        events.sort(key=lambda e: e[0])  # stable: the duplicate pose stays after the original
        for log_ns, topic, schema, msg in events:
            w.write_message(topic=topic, schema=schema, message=msg,
                            log_time=log_ns, publish_time=log_ns)
        w.finish()

    def in_force(cmds, t):
        now = [0.0, 0.0, 0.0]
        for ns, vx, vy, wz in cmds:
            if seconds(ns) <= t:
                now = [vx, vy, wz]
        return now

    for rid, poses, cmds in [("robot1", r1_poses, r1_cmds), ("robot2", r2_poses, r2_cmds)]:
        for ns, x, y, yaw in poses:
            t = seconds(ns)
            theta = yaw_of(quat(yaw))
            vx, vy, wz = in_force(cmds, t)
            c, s = math.cos(theta), math.sin(theta)
            rows.append((t, rid, x, y, theta, c * vx - s * vy, s * vx + c * vy, wz))
    with open(HERE / "ros2_expected.csv", "w") as f:
        f.write("# what swarmlens must read from ros2.mcap (written by make_mcap.py)\n")
        f.write("t,id,x,y,theta,vx,vy,omega\n")
        for r in rows:
            f.write(",".join(repr(v) if isinstance(v, float) else v for v in r) + "\n")


if __name__ == "__main__":
    main()
