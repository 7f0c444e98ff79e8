#!/usr/bin/env python3
"""Writes fixtures/foreign/protobuf.mcap with the official `mcap-protobuf-support` writer, from the same CSV
window as scripts/make_foreign_mcap.py (fixtures/foreign/csv/trip, which that script writes first).

    pip install mcap mcap-protobuf-support
    python3 scripts/make_foreign_protobuf.py    # from the repository root; deterministic output

Messages (package `fot`, built here as descriptors, no protoc needed), Foxglove conventions (a
`google.protobuf.Timestamp timestamp` field, SI units, one topic per device):
- /vehicle/state  fot.VehicleState {timestamp, speed (float, m/s), yaw_rate (float, rad/s)};
- /imu            fot.Imu {timestamp, linear_acceleration {x, y, z} (double)};
- /brake          fot.Brake {pressed (bool)} (no timestamp: time is log_time);
- /objects        fot.ObjectList {timestamp, repeated Object objects {id (uint32), type (enum Object.Type:
  UNKNOWN 0, CAR 1, TRUCK 2, MOTORCYCLE 3, BICYCLE 4, PEDESTRIAN 5), position {x, y, z} (dx, dy), vx_rel,
  ax_rel, width, length (float)}}.
Stamps are absolute: EPOCH + t (EPOCH = 1765800000 s). log_time = stamp + 2 ms (brake + 3 ms).
"""

import csv
from pathlib import Path

from google.protobuf import descriptor_pb2, descriptor_pool, message_factory, timestamp_pb2  # noqa: F401 (registers Timestamp)
from mcap_protobuf.reader import read_protobuf_messages
from mcap_protobuf.writer import Writer

ROOT = Path(__file__).resolve().parent.parent
SRC = ROOT / "fixtures/foreign/csv/trip"
OUT = ROOT / "fixtures/foreign/protobuf.mcap"
EPOCH = 1_765_800_000
TYPES = {"unknown": 0, "car": 1, "truck": 2, "motorcycle": 3, "bicycle": 4, "pedestrian": 5}

F = descriptor_pb2.FieldDescriptorProto


def field(msg, name, number, ftype, type_name=None, repeated=False):
    f = msg.field.add(name=name, number=number, type=ftype,
                      label=F.LABEL_REPEATED if repeated else F.LABEL_OPTIONAL)
    if type_name:
        f.type_name = type_name


def classes():
    fd = descriptor_pb2.FileDescriptorProto(name="fot.proto", package="fot", syntax="proto3",
                                            dependency=["google/protobuf/timestamp.proto"])
    ts = ".google.protobuf.Timestamp"
    v3 = fd.message_type.add(name="Vector3")
    for i, n in enumerate("xyz"):
        field(v3, n, i + 1, F.TYPE_DOUBLE)
    vs = fd.message_type.add(name="VehicleState")
    field(vs, "timestamp", 1, F.TYPE_MESSAGE, ts)
    field(vs, "speed", 2, F.TYPE_FLOAT)
    field(vs, "yaw_rate", 3, F.TYPE_FLOAT)
    imu = fd.message_type.add(name="Imu")
    field(imu, "timestamp", 1, F.TYPE_MESSAGE, ts)
    field(imu, "linear_acceleration", 2, F.TYPE_MESSAGE, ".fot.Vector3")
    br = fd.message_type.add(name="Brake")
    field(br, "pressed", 1, F.TYPE_BOOL)
    obj = fd.message_type.add(name="Object")
    en = obj.enum_type.add(name="Type")
    for name, n in TYPES.items():
        en.value.add(name=name.upper(), number=n)
    field(obj, "id", 1, F.TYPE_UINT32)
    field(obj, "type", 2, F.TYPE_ENUM, ".fot.Object.Type")
    field(obj, "position", 3, F.TYPE_MESSAGE, ".fot.Vector3")
    for i, n in enumerate(["vx_rel", "ax_rel", "width", "length"]):
        field(obj, n, 4 + i, F.TYPE_FLOAT)
    ol = fd.message_type.add(name="ObjectList")
    field(ol, "timestamp", 1, F.TYPE_MESSAGE, ts)
    field(ol, "objects", 2, F.TYPE_MESSAGE, ".fot.Object", repeated=True)
    pool = descriptor_pool.Default()
    pool.Add(fd)
    get = lambda n: message_factory.GetMessageClass(pool.FindMessageTypeByName("fot." + n))
    return {n: get(n) for n in ["VehicleState", "Imu", "Brake", "ObjectList", "Object"]}


def rows(name):
    with open(SRC / name, newline="") as f:
        return list(csv.DictReader(f))


def stamp(msg, t):
    ns = round((EPOCH + t) * 1e9)
    msg.timestamp.seconds, msg.timestamp.nanos = ns // 10**9, ns % 10**9
    return ns


def main():
    c = classes()
    msgs = []  # (log_time, order, topic, message)
    for r in rows("ego.csv"):
        t = float(r["t"])
        vs = c["VehicleState"](speed=float(r["speed"]), yaw_rate=float(r["yaw_rate"]))
        ns = stamp(vs, t)
        msgs.append((ns + 2_000_000, 0, "/vehicle/state", vs))
        imu = c["Imu"]()
        stamp(imu, t)
        imu.linear_acceleration.x, imu.linear_acceleration.z = float(r["accel"]), 9.81
        msgs.append((ns + 2_000_000, 1, "/imu", imu))
        msgs.append((ns + 3_000_000, 2, "/brake", c["Brake"](pressed=r["brake"] == "1")))
    frames = {}
    for r in rows("targets.csv"):
        frames.setdefault(r["t"], []).append(r)
    for ts, objs in frames.items():
        ol = c["ObjectList"]()
        ns = stamp(ol, float(ts))
        for o in objs:
            m = ol.objects.add(id=int(o["id"]), type=TYPES[o["class"]], vx_rel=float(o["vx_rel"]),
                               ax_rel=float(o["ax_rel"]), width=float(o["width"]), length=float(o["length"]))
            m.position.x, m.position.y = float(o["dx"]), float(o["dy"])
        msgs.append((ns + 2_000_000, 3, "/objects", ol))
    msgs.sort(key=lambda m: (m[0], m[1]))
    with open(OUT, "wb") as f:
        w = Writer(f)
        for lt, _, topic, m in msgs:
            w.write_message(topic, m, log_time=lt, publish_time=lt)
        w.finish()
    counts = {}
    with open(OUT, "rb") as f:
        for m in read_protobuf_messages(f):
            counts[m.topic] = counts.get(m.topic, 0) + 1
    print(f"{OUT.relative_to(ROOT)}: {OUT.stat().st_size} bytes, messages per topic {dict(sorted(counts.items()))}")


if __name__ == "__main__":
    main()
