"""Untrusted bags: seeded mutations of a real recording, each with a clean outcome in time.

Every mutant goes through what `bag_replay` does (open, read, pace) and through
`bearing-sim regenerate`. A clean outcome is one of: every message intact; some
damage reported and skipped (a chunk that fails its CRC, a cut, damaged log
times); or a refusal (BagError in the reader, exit 2 with one line in the CLI).
A traceback, a hang or a blow-up in memory is a failure.
"""

import random
import resource
import shutil
import subprocess
import sys
import time
from collections import Counter
from pathlib import Path

import pytest
from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer

from bearing_sim_ros import cli
from bearing_sim_ros.io.bag import BagError, Pacer, open_bag

from conftest import PAPER
from timing import bound

BIN = Path(sys.executable).parent
TIME_BOUND = bound(20.0)  # s per mutant, both paths together
SEED = 20261215


@pytest.fixture(scope="module")
def original(tmp_path_factory):
    """A 1 s recording in 256 kB chunks (about 20 of them)."""
    bag = tmp_path_factory.mktemp("orig") / "bag"
    assert cli.main(["simulate", "--config", str(PAPER), "-d", "1", "-q", "--set",
                     "record_chunk_size=262144", "--record", str(bag)]) == 0
    mcap = next(bag.glob("*.mcap"))
    with open(mcap, "rb") as fh:
        summary = make_reader(fh).get_summary()
    chunks = sorted(c.chunk_start_offset for c in summary.chunk_indexes)
    count = sum(summary.statistics.channel_message_counts.values())
    assert len(chunks) >= 10
    return bag, mcap.name, chunks, count


def mutants(original, tmp_path):
    """(name, bag dir) for every mutation, seeded."""
    bag, mcap_name, chunks, _ = original
    data = (bag / mcap_name).read_bytes()
    meta = (bag / "metadata.yaml").read_text()
    rng = random.Random(SEED)
    out = []

    def make(name, blob=data, meta_text=meta):
        d = tmp_path / name
        d.mkdir()
        (d / mcap_name).write_bytes(bytes(blob))
        (d / "metadata.yaml").write_text(meta_text)
        out.append((name, d))

    for i in range(12):                                  # flipped bytes anywhere
        b = bytearray(data)
        for _ in range(rng.randint(1, 4)):
            b[rng.randrange(len(b))] ^= rng.randint(1, 255)
        make(f"flip{i}", b)
    for i in range(8):                                   # truncations
        make(f"trunc{i}", data[:rng.randrange(len(data))])
    for i in range(4):                                   # the header
        b = bytearray(data)
        for k in range(8, 8 + rng.randint(4, 56)):
            b[k] = rng.randrange(256)
        make(f"header{i}", b)
    for i in range(4):                                   # the summary at the end
        b = bytearray(data)
        for _ in range(rng.randint(1, 8)):
            b[len(b) - 1 - rng.randrange(len(b) // 20)] ^= rng.randint(1, 255)
        make(f"summary{i}", b)
    # A chunk declaring 1 TB uncompressed, and a record length of 2^62.
    b = bytearray(data)
    at = chunks[len(chunks) // 2] + 1 + 8 + 16
    b[at:at + 8] = (1 << 40).to_bytes(8, "little")
    make("huge_chunk", b)
    b = bytearray(data)
    at = chunks[len(chunks) // 3] + 1
    b[at:at + 8] = (1 << 62).to_bytes(8, "little")
    make("huge_record", b)
    for i, text in enumerate([meta[:rng.randrange(len(meta))],      # metadata.yaml damage
                              "\x00\xff garbage: [",
                              meta.replace(mcap_name, "../../../etc/passwd"),
                              meta.replace("nanoseconds_since_epoch:", "nanoseconds_since_epoch: x"
                                           " #"),
                              "rosbag2_bagfile_information: 5\n",
                              meta.replace("bearing_sim.state: complete",
                                           "bearing_sim.state: [1, 2]")]):
        make(f"meta{i}", meta_text=text)
    return out


def read_like_replay(bag_dir):
    """What bag_replay does, without ROS: open, list topics, read and pace every message."""
    bag = open_bag(bag_dir)
    bag.quick_check()
    bag.topics()
    pacer = Pacer(bag.time_range())
    n = sum(1 for m in bag.messages() if pacer.good(m) or True)
    return n, bag, pacer


def test_every_mutant_has_a_clean_outcome_in_time(original, tmp_path, capsys):
    _, _, _, count = original
    outcomes = Counter()
    for name, d in mutants(original, tmp_path):
        started = time.monotonic()
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        try:
            n, bag, pacer = read_like_replay(d)
        except BagError:
            replay = "refused"
        else:
            damaged = bool(bag.cut or bag.damage or pacer.anomalies)
            assert n == count or damaged, (name, n, count)       # a loss is always reported
            replay = "intact" if n == count and not damaged else "damage reported"
        code = cli.main(["regenerate", str(d), str(tmp_path / f"regen-{name}")])
        assert code in (0, 2), name
        err = capsys.readouterr().err
        if code == 2:
            assert len([line for line in err.splitlines() if "error" in line]) == 1, err
        wall = time.monotonic() - started
        assert wall < TIME_BOUND, (name, wall)
        grown = (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before) / 1024
        assert grown < 300, (name, f"peak RSS grew {grown:.0f} MB")
        outcomes[(replay, "regenerated" if code == 0 else "refused")] += 1
    total = sum(outcomes.values())
    assert total == 36
    print(f"\n{total} mutants: " + "; ".join(f"replay {a}, regenerate {b}: {c}"
                                            for (a, b), c in sorted(outcomes.items())))
    # The mutations reach every outcome, so the test sees each path.
    assert {a for a, _ in outcomes} == {"intact", "damage reported", "refused"}


def test_a_corrupt_chunk_is_reported_and_skipped(original, tmp_path):
    bag, mcap_name, chunks, count = original
    data = bytearray((bag / mcap_name).read_bytes())
    data[chunks[4] + 200] ^= 0x55                      # inside the fifth chunk's records
    d = tmp_path / "bag"
    shutil.copytree(bag, d)
    (d / mcap_name).write_bytes(bytes(data))
    n, b, _ = read_like_replay(d)
    assert 0 < count - n < count // 5                   # one chunk of about 20 lost
    assert len(b.damage) == 1 and "CRC mismatch" in b.damage[0]
    res = subprocess.run([str(BIN / "bag_replay"), str(d), "--rate", "50", "--delay", "0"],
                         capture_output=True, text=True, timeout=bound(60))
    assert res.returncode == 0, res.stderr
    assert "CRC mismatch" in res.stderr and "Traceback" not in res.stderr


def test_a_far_log_time_is_never_waited_for(original, tmp_path):
    """A bag without CRCs (another tool's) whose one log time points 30787 s ahead."""
    bag, mcap_name, _, count = original
    d = tmp_path / "bag"
    d.mkdir()
    shutil.copy(bag / "metadata.yaml", d / "metadata.yaml")
    with open(bag / mcap_name, "rb") as src, open(d / mcap_name, "wb") as dst:
        reader = make_reader(src)
        w = Writer(dst, compression=CompressionType.NONE, enable_crcs=False)
        w.start(profile="ros2", library="test")
        summary = reader.get_summary()
        ids = {}
        for sid, s in summary.schemas.items():
            ids[sid] = w.register_schema(s.name, s.encoding, s.data)
        chans = {cid: w.register_channel(c.topic, c.message_encoding, ids[c.schema_id],
                                         c.metadata) for cid, c in summary.channels.items()}
        for i, (_, channel, m) in enumerate(reader.iter_messages()):
            t = m.log_time + (30787 * 10**9 if i == count // 2 else 0)
            w.add_message(chans[channel.id], t, m.data, t)
        w.finish()
    started = time.monotonic()
    res = subprocess.run([str(BIN / "bag_replay"), str(d), "--rate", "10", "--delay", "0"],
                         capture_output=True, text=True, timeout=bound(60))
    assert res.returncode == 0, res.stderr
    assert time.monotonic() - started < bound(20)         # 0.1 s of replay, not 3079 s
    assert "1 messages with damaged log times were sent without waiting" in res.stderr
    assert "outside the recorded range" in res.stderr
