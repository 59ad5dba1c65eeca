"""Writes the fixture logs python_{none,zstd,lz4}.mcap with the official Python
`mcap` writer (pip install mcap zstandard lz4), following docs/log-format.md.

Run once from this directory: python3 make_python_logs.py
The three files hold the same 16 cycles (a /sensors and a /commands message
each, 12 ms apart), in chunks of about 1 kB so that each file has several.
"""

import json
import pathlib
import re

from mcap.writer import CompressionType, Writer

HERE = pathlib.Path(__file__).parent
DOC = (HERE / "../../../../docs/log-format.md").read_text()


def doc_schema(title):
    at = DOC.index(f'"title": "{title}"')
    start = DOC.rindex("```json\n", 0, at) + 8
    return DOC[start : DOC.index("```", start)]


def time_json(t):
    return {"sec": t // 1_000_000_000, "nsec": t % 1_000_000_000}


def cycle(i):
    """The i-th cycle's frames; repr(float) is the shortest round-trip form."""
    t = 3_000_000_000 + i * 10_000_000
    x = float(i)
    sensors = {
        "timestamp_ns": t,
        "timestamp": time_json(t),
        "wheel_speeds_rad_s": [0.1 * x, -0.2 * x, 0.1 + 0.2],
        "leg_joint_positions_rad": [0.01 * x, -0.0, 5e-324],
        "imu_accelerometer_m_s2": [0.0, 0.0, 9.81 + x * 1e-3],
        "imu_gyroscope_rad_s": [1.0 / (x + 3.0), 0.0, -1e-300],
    }
    commands = {
        "timestamp_ns": t,
        "timestamp": time_json(t),
        "wheel_speed_targets_rad_s": [0.5 * x, -0.25 * x, 1.0 / 3.0],
        "leg_joint_targets_rad": [0.0, -0.0, 0.001 * x],
    }
    return t, sensors, commands


def write(name, compression):
    with open(HERE / name, "wb") as f:
        w = Writer(f, chunk_size=1024, compression=compression)
        w.start(profile="", library="python-mcap fixture")
        s = w.register_schema("omnimpc.SensorFrame.v1", "jsonschema",
                              doc_schema("omnimpc.SensorFrame.v1").encode())
        c = w.register_schema("omnimpc.CommandFrame.v1", "jsonschema",
                              doc_schema("omnimpc.CommandFrame.v1").encode())
        sc = w.register_channel("/sensors", "json", s)
        cc = w.register_channel("/commands", "json", c)
        w.add_metadata("omnimpc.log", {"format_version": "1", "cycle_period_ns": "10000000"})
        for i in range(16):
            t, sensors, commands = cycle(i)
            w.add_message(sc, t, json.dumps(sensors).encode(), t, sequence=i)
            w.add_message(cc, t, json.dumps(commands).encode(), t, sequence=i)
        w.finish()


write("python_none.mcap", CompressionType.NONE)
write("python_zstd.mcap", CompressionType.ZSTD)
write("python_lz4.mcap", CompressionType.LZ4)
