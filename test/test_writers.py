"""The block-by-block NPZ writer: a valid zip, exact contents, nothing partial."""

import subprocess
import zipfile

import numpy as np
import pytest

from bearing_sim_ros.datasets.writers import NpzWriter
from bearing_sim_ros.simulation import CHANNEL_COLUMNS, Session

from conftest import paper_config


def write_run(path, blocks, columns):
    n = sum(b.n for b in blocks)
    w = NpzWriter(path, n, columns)
    for b in blocks:
        w.append({**b.channels, "t": b.t})
    w.finish({"config": np.array("cfg: 1"), "version": np.array("x")})


def test_a_run_written_in_place_equals_the_session_and_savez(tmp_path):
    session = Session(paper_config(sensor__noise_stddev=0.1))
    blocks = [session.advance() for _ in range(7)]
    write_run(tmp_path / "a.npz", blocks, CHANNEL_COLUMNS)
    with np.load(tmp_path / "a.npz") as z:
        assert set(z.files) == set(CHANNEL_COLUMNS) | {"config", "version"}
        for name in CHANNEL_COLUMNS:
            want = np.concatenate([b.t if name == "t" else b.channels[name] for b in blocks])
            assert z[name].dtype == np.float64 and np.array_equal(z[name], want), name
        assert str(z["config"]) == "cfg: 1"
    with zipfile.ZipFile(tmp_path / "a.npz") as zf:
        assert zf.testzip() is None                  # every CRC checks out
        assert all(i.compress_type == zipfile.ZIP_STORED for i in zf.infolist())
    # The same arrays through numpy.savez read back the same.
    np.savez(tmp_path / "b.npz", **{k: np.load(tmp_path / "a.npz")[k] for k in CHANNEL_COLUMNS})
    with np.load(tmp_path / "a.npz") as a, np.load(tmp_path / "b.npz") as b:
        assert all(np.array_equal(a[k], b[k]) for k in CHANNEL_COLUMNS)
    res = subprocess.run(["unzip", "-tq", str(tmp_path / "a.npz")], capture_output=True,
                         text=True)
    if res.returncode != 127:                         # unzip may not be installed
        assert res.returncode == 0, res.stdout + res.stderr
    # Equal data, equal bytes (fixed dates).
    write_run(tmp_path / "c.npz", blocks, CHANNEL_COLUMNS)
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "c.npz").read_bytes()


def test_a_short_long_or_interrupted_run_leaves_no_file(tmp_path):
    cols = {"t": 0, "x": 2}
    w = NpzWriter(tmp_path / "r.npz", 10, cols)
    w.append({"t": np.zeros(6), "x": np.zeros((6, 2))})
    with pytest.raises(ValueError, match="more than the 10 rows"):
        w.append({"t": np.zeros(6), "x": np.zeros((6, 2))})
    with pytest.raises(ValueError, match="announced"):
        w.finish()
    assert list(tmp_path.iterdir()) == []
    w = NpzWriter(tmp_path / "r.npz", 10, cols)
    w.append({"t": np.zeros(4), "x": np.zeros((4, 2))})
    w.discard()                                       # Ctrl-C, an error elsewhere
    assert list(tmp_path.iterdir()) == []
