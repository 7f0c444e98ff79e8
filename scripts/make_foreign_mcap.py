#!/usr/bin/env python3
"""Writes fixtures/foreign/: a ROS 2 MCAP (CDR, `ros2msg` schemas) made with the official `mcap-ros2-support`
writer from a time window of a canonical CSV trip, the same window as a canonical CSV trip, and the mapping.

    pip install mcap mcap-ros2-support
    python3 scripts/make_foreign_mcap.py    # from the repository root; deterministic output

Source: fixtures/synth/csv/trip_0001, rows with 40 <= t <= 72 s (braking event 1 of truth.csv, onset 58.29 s).
Topics, one device each, as a ROS 2 driving stack publishes them:
- /vehicle/status/velocity  autoware_vehicle_msgs/msg/VelocityReport: header.stamp, longitudinal_velocity
  (float32, km/h here so that the mapping's units are exercised), heading_rate (float32, rad/s = yaw_rate);
- /sensing/imu/imu_data     sensor_msgs/msg/Imu: header.stamp, linear_acceleration.x = accel (float64);
- /vehicle/status/brake     std_msgs/msg/Bool: data = brake (no header: time is log_time);
- /perception/objects       fot_msgs/msg/ObjectArray: header.stamp, objects[] {id, classification (uint8,
  Autoware codes: 1 car, 2 truck, 5 motorcycle, 6 bicycle, 7 pedestrian, 0 unknown), dx, dy, vx_rel, ax_rel,
  width, length (float32)}.
Stamps are absolute: EPOCH + t (EPOCH = 1765800000 s). log_time = stamp + 2 ms (brake + 3 ms).
"""

import csv
from pathlib import Path

from mcap_ros2.reader import read_ros2_messages
from mcap_ros2.writer import Writer

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "fixtures/synth/csv/trip_0001"
OUT = ROOT / "fixtures/foreign"
T0, T1 = 40.0, 72.0
EPOCH = 1_765_800_000
SEP = "=" * 80 + "\n"

HEADER = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
TIME = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
VELOCITY = ("std_msgs/Header header\nfloat32 longitudinal_velocity\nfloat32 lateral_velocity\nfloat32 heading_rate\n"
            + SEP + HEADER + SEP + TIME)
VEC3 = "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
QUAT = "MSG: geometry_msgs/Quaternion\nfloat64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
IMU = ("# sensor_msgs/Imu\nstd_msgs/Header header\ngeometry_msgs/Quaternion orientation\n"
       "float64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\n"
       "float64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\n"
       "float64[9] linear_acceleration_covariance\n" + SEP + HEADER + SEP + TIME + SEP + QUAT + SEP + VEC3)
BOOL = "bool data\n"
OBJECTS = ("std_msgs/Header header\nObject[] objects\n" + SEP + HEADER + SEP + TIME + SEP
           + "MSG: fot_msgs/Object\nuint8 UNKNOWN=0\nuint8 CAR=1\nuint8 TRUCK=2\nuint8 MOTORCYCLE=5\n"
           "uint8 BICYCLE=6\nuint8 PEDESTRIAN=7\nuint32 id\nuint8 classification\nfloat32 dx\nfloat32 dy\n"
           "float32 vx_rel\nfloat32 ax_rel\nfloat32 width\nfloat32 length\n")
CLASS_CODE = {"unknown": 0, "car": 1, "truck": 2, "motorcycle": 5, "bicycle": 6, "pedestrian": 7}


def rows(name):
    with open(SRC / name, newline="") as f:
        return [r for r in csv.DictReader(f) if T0 <= float(r["t"]) <= T1]


def stamp(t):
    ns = round((EPOCH + t) * 1e9)
    return {"sec": ns // 10**9, "nanosec": ns % 10**9}, ns


def header(t):
    st, ns = stamp(t)
    return {"stamp": st, "frame_id": "base_link"}, ns


def write_csv(path, fields, data):
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(fields)
        for r in data:
            w.writerow([r[k] for k in fields])


def main():
    ego, targets = rows("ego.csv"), rows("targets.csv")
    (OUT / "csv/trip").mkdir(parents=True, exist_ok=True)
    write_csv(OUT / "csv/trip/ego.csv", ["t", "speed", "accel", "brake", "yaw_rate"], ego)
    write_csv(OUT / "csv/trip/targets.csv", ["t", "id", "class", "dx", "dy", "vx_rel", "ax_rel", "width", "length"],
              targets)
    (OUT / "csv/trip/trip.toml").write_text('id = "trip"\nvehicle = "synth"\nsource = "synth"\nnotes = ""\n')
    msgs = []  # (log_time, order, topic, schema key, message)
    for r in ego:
        t = float(r["t"])
        h, ns = header(t)
        msgs.append((ns + 2_000_000, 0, "/vehicle/status/velocity", "vel",
                     {"header": h, "longitudinal_velocity": float(r["speed"]) * 3.6, "lateral_velocity": 0.0,
                      "heading_rate": float(r["yaw_rate"])}))
        zero = {"x": 0.0, "y": 0.0, "z": 0.0}
        msgs.append((ns + 2_000_000, 1, "/sensing/imu/imu_data", "imu",
                     {"header": h, "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
                      "orientation_covariance": [0.0] * 9, "angular_velocity": zero,
                      "angular_velocity_covariance": [0.0] * 9,
                      "linear_acceleration": {"x": float(r["accel"]), "y": 0.0, "z": 9.81},
                      "linear_acceleration_covariance": [0.0] * 9}))
        msgs.append((ns + 3_000_000, 2, "/vehicle/status/brake", "brake", {"data": r["brake"] == "1"}))
    frames = {}
    for r in targets:
        frames.setdefault(r["t"], []).append(r)
    for ts, objs in frames.items():
        h, ns = header(float(ts))
        msgs.append((ns + 2_000_000, 3, "/perception/objects", "obj",
                     {"header": h, "objects": [
                         {"id": int(o["id"]), "classification": CLASS_CODE[o["class"]], "dx": float(o["dx"]),
                          "dy": float(o["dy"]), "vx_rel": float(o["vx_rel"]), "ax_rel": float(o["ax_rel"]),
                          "width": float(o["width"]), "length": float(o["length"])} for o in objs]}))
    msgs.sort(key=lambda m: (m[0], m[1]))
    path = OUT / "ros2.mcap"
    with open(path, "wb") as f:
        w = Writer(f)
        schemas = {
            "vel": w.register_msgdef("autoware_vehicle_msgs/msg/VelocityReport", VELOCITY),
            "imu": w.register_msgdef("sensor_msgs/msg/Imu", IMU),
            "brake": w.register_msgdef("std_msgs/msg/Bool", BOOL),
            "obj": w.register_msgdef("fot_msgs/msg/ObjectArray", OBJECTS),
        }
        for lt, _, topic, key, m in msgs:
            w.write_message(topic, schemas[key], m, log_time=lt, publish_time=lt)
        w.finish()
    # Read back with the official reader: every message decodes.
    counts = {}
    with open(path, "rb") as f:
        for m in read_ros2_messages(f):
            counts[m.channel.topic] = counts.get(m.channel.topic, 0) + 1
    print(f"{path.relative_to(ROOT)}: {path.stat().st_size} bytes, messages per topic {dict(sorted(counts.items()))}")


if __name__ == "__main__":
    main()
