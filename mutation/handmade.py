"""Hand-made mutants of each documented threshold and integrity check (issue 29), each
run against the one test that guards it: every mutant must fail that test, and the test
must pass unmutated.

    .venv/bin/python mutation/handmade.py

Works in a scratch copy of the tree (never the checkout); prints one line per mutant and
exits 1 if a mutant survives or a guarding test fails unmutated. About 3 minutes."""

import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

SRC = Path(__file__).resolve().parents[1]
W = Path(tempfile.mkdtemp(prefix="handmade-")) / "tree"
shutil.copytree(SRC, W, symlinks=True,
                ignore=shutil.ignore_patterns(".git", "_build", "__pycache__", ".venv"))
TI = "test/test_integrity.py::"; TD = "test/test_detector_boundaries.py::"
M = [
 ("line threshold: >= 0 becomes > 0", "bearing_sim_ros/diagnosis/detector.py", "        if best < 0.0:\n", "        if best <= 0.0:\n", TD+"test_line_threshold_decides_exactly_at_the_family_score"),
 ("line threshold: default 12 dB becomes 12.5", "bearing_sim_ros/diagnosis/detector.py", "line_threshold: float = 12.0", "line_threshold: float = 12.5", TD+"test_the_defaults_are_the_documented_values"),
 ("outer threshold applied to the inner family", "bearing_sim_ros/diagnosis/detector.py", 'self.outer_threshold if kind == "outer" else', 'self.outer_threshold if kind != "ball" else', TD+"test_line_threshold_decides_exactly_at_the_family_score"),
 ("kurtosis floor: < becomes <=", "bearing_sim_ros/diagnosis/detector.py", "        if band.kurtosis < self.outer_min_sk:\n", "        if band.kurtosis <= self.outer_min_sk:\n", TD+"test_outer_threshold_and_the_kurtosis_floor_decide_exactly_at_their_values"),
 ("band-power floor: >= becomes >", "bearing_sim_ros/diagnosis/detector.py", "x)) >= min_rms:", "x)) > min_rms:", TD+"test_min_band_rms_keeps_a_band_of_exactly_that_level_and_drops_a_quieter_one"),
 ("inner sideband at bpfi - 2 fr", "bearing_sim_ros/diagnosis/detector.py", '("bpfi-fr", r.bpfi - 1.0)', '("bpfi-fr", r.bpfi - 2.0)', TD+"test_every_reported_line_is_measured_at_its_theoretical_frequency"),
 ("third outer harmonic at 4 bpfo", "bearing_sim_ros/diagnosis/detector.py", '("3bpfo", 3 * r.bpfo)', '("3bpfo", 4 * r.bpfo)', TD+"test_every_reported_line_is_measured_at_its_theoretical_frequency"),
 ("ball sideband at 2bsf + 2 ftf", "bearing_sim_ros/diagnosis/detector.py", '("two_bsf+ftf", r.two_bsf + r.ftf)', '("two_bsf+ftf", r.two_bsf + 2 * r.ftf)', TD+"test_every_reported_line_is_measured_at_its_theoretical_frequency"),
 ("replay jump limit: > becomes >=", "bearing_sim_ros/io/bag.py", "t - self.last > MAX_JUMP_NS:", "t - self.last >= MAX_JUMP_NS:", TI+"test_a_log_time_jump_of_the_documented_limit_is_waited_for_and_one_more_ns_is_not"),
 ("replay jump limit: 1 ns more", "bearing_sim_ros/io/bag.py", "MAX_JUMP_NS = 5_000_000_000", "MAX_JUMP_NS = 5_000_000_001", TI+"test_a_log_time_jump_of_the_documented_limit_is_waited_for_and_one_more_ns_is_not"),
 ("chunk size limit: > becomes >=", "bearing_sim_ros/io/bag.py", "elif rec.uncompressed_size > MAX_CHUNK_BYTES:", "elif rec.uncompressed_size >= MAX_CHUNK_BYTES:", TI+"test_a_chunk_declaring_the_largest_documented_size_is_read_and_one_byte_more_is_not"),
 ("record size limit one byte larger", "bearing_sim_ros/io/bag.py", "MAX_RECORD_BYTES = MAX_CHUNK_BYTES\n", "MAX_RECORD_BYTES = MAX_CHUNK_BYTES + 1\n", TI+"test_a_record_at_the_size_limit_is_read_and_one_byte_over_is_reported"),
 ("metadata.yaml limit: > becomes >=", "bearing_sim_ros/io/bag.py", "if meta.stat().st_size > MAX_METADATA_BYTES:", "if meta.stat().st_size >= MAX_METADATA_BYTES:", TI+"test_metadata_yaml_of_the_size_limit_opens_and_one_byte_more_is_refused"),
 ("free-space floor: < becomes <=", "bearing_sim_ros/io/recorder.py", "self.free < self.min_free_bytes:", "self.free <= self.min_free_bytes:", TI+"test_recording_stops_below_the_free_space_floor_and_not_at_it"),
 ("chunk CRC not checked", "bearing_sim_ros/io/bag.py", "                    inner = breakup_chunk(rec, validate_crc=True)", "                    inner = breakup_chunk(rec, validate_crc=False)", TI+"test_a_damaged_chunk_is_reported_by_its_crc_and_only_its_messages_are_lost"),
 ("data-section CRC not checked", "bearing_sim_ros/io/bag.py", "emit_chunks=True, validate_crcs=True,", "emit_chunks=True, validate_crcs=False,", TI+"test_a_changed_config_value_between_the_chunks_is_reported_by_the_data_crc"),
 ("summary CRC compared to itself", "bearing_sim_ros/io/bag.py", "        if crc != footer.summary_crc:", "        if crc != crc:", TI+"test_a_changed_statistic_in_the_summary_is_reported_by_the_summary_crc"),
 ("per-topic count check dropped", "bearing_sim_ros/io/bag.py", "            if declared != held:\n                self.damage.append(f\"metadata.yaml declares {declared!r} messages on", "            if False:\n                self.damage.append(f\"metadata.yaml declares {declared!r} messages on", TI+"test_metadata_yaml_counts_that_parse_but_lie_are_reported"),
 ("total count check dropped", "bearing_sim_ros/io/bag.py", "        if declared != held:\n            self.damage.append(f\"metadata.yaml declares {declared!r} messages in all", "        if False:\n            self.damage.append(f\"metadata.yaml declares {declared!r} messages in all", TI+"test_metadata_yaml_counts_that_parse_but_lie_are_reported"),
]
py = sys.executable
env = dict(os.environ, PYTHONDONTWRITEBYTECODE="1")
def run(test):
    return subprocess.run([py, "-m", "pytest", "-q", "-x", "-p", "no:cacheprovider", test], cwd=W,
                          capture_output=True, text=True, env=env)
bad = 0
tests = sorted({m[4] for m in M})
for t in tests:
    r = run(t)
    print(("passes " if r.returncode == 0 else "FAILS UNMUTATED ") + t, flush=True)
    bad += r.returncode != 0
for what, f, old, new, test in M:
    p = W / f; s = p.read_text()
    assert s.count(old) == 1, (what, s.count(old))
    p.write_text(s.replace(old, new))
    try:
        r = run(test)
    finally:
        p.write_text(s)
    ok = r.returncode != 0
    bad += not ok
    print(f"{'killed  ' if ok else 'SURVIVED'}  {what}  [{test.split('::')[1]}]", flush=True)
print("all killed" if not bad else f"{bad} problems")
shutil.rmtree(W.parent)
sys.exit(1 if bad else 0)
