"""The filter designs kept on disk (physics/designs.py): scipy's numbers exactly, fresh or
read back; a new process that finds them does not import scipy.signal; a damaged file is
designed again; a cache that cannot be written is passed over."""

import math
import os
import subprocess
import sys

import numpy as np
import pytest
from scipy import signal

from bearing_sim_ros.io.messages import Decimator
from bearing_sim_ros.physics import designs, sensor

from conftest import ROOT


@pytest.fixture
def cache(tmp_path, monkeypatch):
    folder = tmp_path / "designs"
    monkeypatch.setattr(designs, "cache_dir", lambda: folder)
    return folder


def counted(make):
    calls = []

    def design():
        calls.append(1)
        return make()
    return design, calls


def butter():
    return signal.butter(8, 0.4 * 12000.0, fs=48000.0, output="sos")


def test_a_design_is_scipys_to_the_last_bit_fresh_and_read_back(cache):
    design, calls = counted(butter)
    first = designs.designed("antialias", (12000.0, 4), design, (4, 6))
    assert len(calls) == 1 and np.array_equal(first, butter())
    assert [p.suffix for p in cache.iterdir()] == [".npy"]      # no partial file left
    again = designs.designed("antialias", (12000.0, 4), design, (4, 6))
    assert len(calls) == 1 and np.array_equal(again, butter())  # read back, not designed
    assert not again.flags.writeable and again.dtype == np.float64


def test_the_rigs_designs_are_the_ones_scipy_makes(cache):
    """The anti-alias filter, the mount resonance and the IMU decimator, each from the
    cache's second reading, against scipy's own calls as the rig made them before."""
    for _ in range(2):
        aa = sensor._antialias_sections.__wrapped__(12000.0, 4)
        mount = sensor._mount_sections.__wrapped__(3500.0, 0.05, 48000.0)
        imu = Decimator(48000, 1000.0, 4)
    assert np.array_equal(aa, signal.butter(8, 4800.0, fs=48000.0, output="sos"))
    w = 2 * 48000.0 * math.tan(math.pi * 3500.0 / 48000.0)
    assert np.array_equal(mount, signal.tf2sos(*signal.bilinear(
        [2 * 0.05 * w, w * w], [1.0, 2 * 0.05 * w, w * w], 48000.0)))
    sos = signal.butter(8, 400.0, fs=48000, output="sos")
    assert np.array_equal(imu.sos, sos) and imu.sos.flags.writeable
    impulse = signal.sosfilt(sos, np.r_[1.0, np.zeros(20 * 48 + 2000)])
    assert imu.noise_gain == float(np.sum(impulse ** 2))
    assert len(list(cache.iterdir())) == 4


CHILD = """
import sys
from pathlib import Path
from bearing_sim_ros.physics import designs
designs.cache_dir = lambda: Path({folder!r})
from bearing_sim_ros.rig.config import load_config
from bearing_sim_ros.rig.frontend import Rig
rig = Rig(load_config({config!r}, {{"fault.type": "ball"}}))
block, messages = rig.step()
print("scipy.signal" in sys.modules, block.channels["right/accel"].tobytes().hex()[:4000])
"""


def test_a_new_process_reads_the_designs_and_does_not_import_scipy_signal(tmp_path):
    code = CHILD.format(folder=str(tmp_path / "designs"),
                        config=str(ROOT / "config" / "cwru_realistic_12k.yaml"))
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))
    outs = [subprocess.run([sys.executable, "-c", code], env=env, cwd=tmp_path,
                           capture_output=True, text=True, check=True).stdout.split()
            for _ in range(2)]
    assert outs[0][0] == "True" and outs[1][0] == "False"      # designed, then read back
    assert outs[0][1] == outs[1][1]                            # the same samples
    assert {p.name.split("-")[0] for p in (tmp_path / "designs").iterdir()} == {
        "antialias", "mount", "imu_lowpass", "imu_noise_gain"}


@pytest.mark.parametrize("damage", [
    lambda p: p.write_bytes(b"not a numpy file"),
    lambda p: p.write_bytes(p.read_bytes()[:100]),                       # torn
    lambda p: np.save(p, np.zeros((3, 6))),                              # another shape
    lambda p: np.save(p, np.full((4, 6), np.nan)),                       # not finite
    lambda p: np.save(p, butter().astype(np.float32)),                   # another dtype
    lambda p: np.save(p, np.array([None] * 24, dtype=object).reshape(4, 6)),   # pickled
])
def test_a_damaged_or_foreign_file_is_designed_again_and_replaced(cache, damage):
    design, calls = counted(butter)
    designs.designed("antialias", (12000.0, 4), design, (4, 6))
    path, = cache.iterdir()
    damage(path)
    got = designs.designed("antialias", (12000.0, 4), design, (4, 6))
    assert len(calls) == 2 and np.array_equal(got, butter())
    assert np.array_equal(np.load(path), butter())                     # replaced


def test_a_cache_that_cannot_be_written_is_passed_over(tmp_path, monkeypatch):
    blocker = tmp_path / "a file"
    blocker.write_text("")
    monkeypatch.setattr(designs, "cache_dir", lambda: blocker / "designs")
    design, calls = counted(butter)
    for _ in range(2):
        assert np.array_equal(designs.designed("antialias", (12000.0, 4), design, (4, 6)),
                              butter())
    assert len(calls) == 2 and blocker.read_text() == ""


def test_a_design_of_another_shape_is_returned_and_not_kept(cache):
    got = designs.designed("antialias", (12000.0, 4), butter, (3, 6))
    assert np.array_equal(got, butter()) and not cache.exists()


def test_the_file_names_every_argument_to_the_bit_and_the_versions(cache, monkeypatch):
    one = designs._file("mount", (3500.0, 0.05, 48000.0))
    assert one == designs._file("mount", (3500.0, 0.05, 48000.0))
    assert one != designs._file("mount", (3500.0, float(np.nextafter(0.05, 1.0)), 48000.0))
    assert one != designs._file("antialias", (3500.0, 0.05, 48000.0))
    assert designs._file("antialias", (12000.0, 4)) != designs._file("antialias", (12000.0, 5))
    import scipy
    monkeypatch.setattr(scipy, "__version__", scipy.__version__ + ".post1")
    assert one != designs._file("mount", (3500.0, 0.05, 48000.0))
    with pytest.raises(TypeError, match="not a float or an int"):
        designs._file("mount", (True,))


def test_the_cache_is_beside_the_package_or_in_the_users_cache_when_that_is_read_only(
        tmp_path, monkeypatch):
    monkeypatch.setattr(designs.os, "access", lambda path, mode: True)
    assert designs.cache_dir() == ROOT / "bearing_sim_ros" / "physics" / "__pycache__" / \
        "designs"
    monkeypatch.setattr(designs.os, "access", lambda path, mode: False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    assert designs.cache_dir() == tmp_path / "bearing_sim_ros" / "designs"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert designs.cache_dir() == tmp_path / "home" / ".cache" / "bearing_sim_ros" / "designs"
