"""One dataset run as a worker executes it, without a cluster: its file, its manifest row,
what a failure leaves, and when a finished run may be reused."""

import json
import os

import numpy as np
import pytest

from bearing_sim_ros.datasets.design import loads_design
from bearing_sim_ros.datasets.runner import execute, resumable, sha256_of

from conftest import ROOT

BASE = f"base: {ROOT}/config/paper_jis6306.yaml\n"


def specs(text, tmp_path):
    return loads_design(BASE + text, tmp_path / "design.yaml").runs


def run(spec, out):
    (out / "runs").mkdir(parents=True, exist_ok=True)
    return execute(spec, str(out))


def test_a_healthy_runs_row_says_no_fault(tmp_path):
    spec, = specs("duration: 0.05\ngrid: {fault.type: [none]}\n", tmp_path)
    row = run(spec, tmp_path)
    assert row["status"] == "ok" and row["error"] == ""
    assert (row["label"], row["fault_bearing"], row["fault_count"]) == ("none", "", 0)
    assert (row["fault_diameter_m"], row["onset_s"], row["load_zone_fraction"]) == (0.0, -1.0,
                                                                                   0.0)
    assert row["fault.type"] == "none" and row["seed"] == spec.overrides["sensor.seed"]
    assert row["sha256"] == sha256_of(tmp_path / spec.file)


@pytest.mark.parametrize("duration,blocks", [
    ("0.02", 1),                # exactly one block of 960 at 48 kHz
    ("1.0e-12", 1),             # any positive length gets one block
    ("0.021", 2),               # a part block rounds up
    ("0.14", 7), ("0.56", 28),  # 0.14 * 48000 = 6720.000000000001: no extra block
    ("2.3", 115),
])
def test_a_run_has_whole_blocks_covering_its_duration(tmp_path, duration, blocks):
    spec, = specs(f"duration: {duration}\nchannels: [shaft/speed]\n", tmp_path)
    row = run(spec, tmp_path)
    assert row["status"] == "ok" and row["samples"] == 960 * blocks
    with np.load(tmp_path / spec.file) as z:
        assert z["t"].shape == (960 * blocks,) and z["shaft/speed"].shape == (960 * blocks,)


def test_the_label_is_the_first_fault_when_a_scenario_adds_another(tmp_path):
    (tmp_path / "s.yaml").write_text(
        "events:\n  - {at: 0.0, fault: {type: ball, bearing: left, diameter: 3.0e-4}}\n")
    spec, = specs("duration: 0.04\nscenario: s.yaml\ngrid: {fault.type: [outer]}\n", tmp_path)
    row = run(spec, tmp_path)
    assert row["status"] == "ok" and row["fault_count"] == 2
    assert row["faults"] == "outer@right,ball@left"          # every fault, for multi-label
    assert (row["label"], row["fault_bearing"]) == ("outer", "right")


def test_a_failed_run_reports_the_first_line_and_leaves_no_partial_file(tmp_path, monkeypatch):
    spec, = specs("duration: 0.1\n", tmp_path)
    from bearing_sim_ros.rig import session as simulation
    real = simulation.Session.advance
    calls = []

    def breaks_later(self, *a, **k):
        calls.append(1)
        if len(calls) == 3:
            raise RuntimeError("disk on fire\nsecond line\nthird line")
        return real(self, *a, **k)
    monkeypatch.setattr(simulation.Session, "advance", breaks_later)
    row = run(spec, tmp_path)
    assert (row["status"], row["error"]) == ("failed", "RuntimeError: disk on fire")
    assert list((tmp_path / "runs").iterdir()) == [] and list((tmp_path / ".tmp").iterdir()) == []


def test_a_run_that_fails_before_it_writes_is_a_failed_row_not_a_crash(tmp_path):
    spec, = specs("duration: 0.1\n", tmp_path)
    broken = spec.__class__(**{**spec.__dict__, "base_yaml": "bearing_sim: [1"})
    row = run(broken, tmp_path)
    assert row["status"] == "failed" and row["error"].startswith("ConfigError: base: malformed")


def test_the_partial_files_directory_is_made_again_if_it_goes_between_runs(tmp_path):
    """A worker makes ``.tmp`` at its first run and relies on it after; if something
    removes it in between, the next run makes it again instead of failing."""
    first, second = specs("duration: 0.02\nrepeats: 2\n", tmp_path)
    assert run(first, tmp_path)["status"] == "ok" and (tmp_path / ".tmp").is_dir()
    os.rmdir(tmp_path / ".tmp")
    row = run(second, tmp_path)
    assert row["status"] == "ok" and row["sha256"] == sha256_of(tmp_path / second.file)
    assert list((tmp_path / ".tmp").iterdir()) == []


def test_a_mat_run_is_in_g_and_leaves_no_spool(tmp_path):
    spec, = specs("duration: 0.04\nformat: mat\n", tmp_path)
    row = run(spec, tmp_path)
    assert row["status"] == "ok" and (tmp_path / spec.file).is_file()
    assert list((tmp_path / ".tmp").iterdir()) == []


# -- resuming: a finished run is reused only when its file, sidecar and spec agree ---------

@pytest.fixture
def finished(tmp_path):
    spec, = specs("duration: 0.04\n", tmp_path)
    row = run(spec, tmp_path)
    assert row["status"] == "ok"
    return spec, tmp_path


def test_a_finished_run_is_reused_with_its_row(finished):
    spec, out = finished
    row = resumable(spec, out)
    assert row is not None and row["run_id"] == spec.run_id and row["status"] == "ok"
    saved = json.loads((out / spec.file).with_suffix(".json").read_text())
    assert saved["digest"] == spec.digest() and saved["row"] == row


def test_a_missing_file_or_sidecar_means_run_again(finished):
    spec, out = finished
    target = out / spec.file
    data = target.read_bytes()
    target.unlink()
    assert resumable(spec, out) is None             # sidecar alone: never trusted
    target.write_bytes(data)
    target.with_suffix(".json").unlink()
    assert resumable(spec, out) is None


def test_a_corrupt_or_unreadable_sidecar_means_run_again(finished):
    spec, out = finished
    sidecar = (out / spec.file).with_suffix(".json")
    text = sidecar.read_text()
    sidecar.write_text(text[:len(text) // 2])
    assert resumable(spec, out) is None
    sidecar.write_text(text)
    if os.geteuid() != 0:                           # root reads through any mode
        sidecar.chmod(0)
        try:
            assert resumable(spec, out) is None
        finally:
            sidecar.chmod(0o644)
    assert resumable(spec, out) is not None


def test_every_torn_sidecar_means_run_again(finished):
    """The sidecar is written in place, not renamed: no strict prefix of it is JSON, so a
    worker killed while writing it leaves a run that is made again."""
    spec, out = finished
    sidecar = (out / spec.file).with_suffix(".json")
    data = sidecar.read_bytes()
    for cut in range(len(data)):
        sidecar.write_bytes(data[:cut])
        assert resumable(spec, out) is None, cut
    sidecar.write_bytes(data)
    assert resumable(spec, out) is not None


def test_a_sidecar_whose_write_fails_is_removed_and_its_run_fails(tmp_path, monkeypatch):
    spec, = specs("duration: 0.02\n", tmp_path)
    from bearing_sim_ros.datasets import writers
    real = writers.os.write

    def full_disk(fd, data):
        real(fd, bytes(data[:100]))
        raise OSError(28, "No space left on device")
    monkeypatch.setattr(writers.os, "write", full_disk)
    row = run(spec, tmp_path)
    monkeypatch.undo()
    assert row["status"] == "failed" and "No space left" in row["error"]
    assert not (tmp_path / spec.file).with_suffix(".json").exists()
    assert resumable(spec, tmp_path) is None
    assert run(spec, tmp_path)["status"] == "ok" and resumable(spec, tmp_path) is not None


def test_a_changed_spec_a_failed_row_or_a_changed_file_means_run_again(finished):
    spec, out = finished
    other = spec.__class__(**{**spec.__dict__, "duration": 0.06})
    assert other.digest() != spec.digest() and resumable(other, out) is None
    sidecar = (out / spec.file).with_suffix(".json")
    saved = json.loads(sidecar.read_text())
    saved["row"]["status"] = "failed"
    sidecar.write_text(json.dumps(saved))
    assert resumable(spec, out) is None
    saved["row"]["status"] = "ok"
    sidecar.write_text(json.dumps(saved))
    target = out / spec.file
    data = bytearray(target.read_bytes())
    data[-100] ^= 1
    target.write_bytes(bytes(data))
    assert resumable(spec, out) is None


def test_the_checksum_reads_files_of_any_size_in_pieces(tmp_path):
    import hashlib
    for size in (0, 1, (1 << 20) - 1, 1 << 20, (1 << 20) + 1, 3 * (1 << 20) + 5):
        p = tmp_path / f"f{size}"
        p.write_bytes(os.urandom(size))
        assert sha256_of(p) == hashlib.sha256(p.read_bytes()).hexdigest()
