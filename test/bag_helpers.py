"""Independent readers for recorded bags."""

from pathlib import Path

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory
from rosbags.highlevel import AnyReader
from rosbags.typesys import Stores, get_typestore
from timing import bound


def rosbags_messages(path):
    """[(topic, msgtype, log_time, decoded)] via rosbags.highlevel.AnyReader."""
    out = []
    with AnyReader([Path(path)], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as r:
        for conn, t, raw in r.messages():
            out.append((conn.topic, conn.msgtype, t, r.deserialize(raw, conn.msgtype)))
    return out


def mcap_messages(path):
    """[(topic, schema name, log_time, decoded)] via mcap + mcap_ros2, every file in order."""
    out = []
    files = sorted(Path(path).glob("*.mcap"), key=lambda p: int(p.stem.rsplit("_", 1)[1])) \
        if Path(path).is_dir() else [Path(path)]
    for f in files:
        with open(f, "rb") as fh:
            reader = make_reader(fh, decoder_factories=[DecoderFactory()])
            for schema, channel, message, decoded in reader.iter_decoded_messages():
                out.append((channel.topic, schema.name, message.log_time, decoded))
    return out


def block_arrays(messages, topic):
    """(t0 list, samples stacked) of one full-rate topic from decoded messages."""
    rows = [m for m in messages if m[0] == topic]
    t0 = [float(m[3].data[0]) for m in rows]
    seq = [int(m[3].data[2]) for m in rows]
    samples = np.concatenate([np.asarray(m[3].data[4:]).reshape(-1, 2) for m in rows])
    return np.array(t0), np.array(seq), samples


def wait_for_bag(bag, min_bytes, timeout=bound(60.0)):
    """Wait until the bag's first .mcap file holds more than ``min_bytes``."""
    import time
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        files = list(bag.glob("*.mcap")) if bag.exists() else []
        if files and files[0].stat().st_size > min_bytes:
            return
        time.sleep(0.05)
