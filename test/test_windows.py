"""Windows, leak-free splits, Parquet shards and the audit: datasets for machine learning.

The windows are checked against the runs' own samples; each normalisation and
transform against values worked out by hand; the split rules over random
manifests (no run and no installation in two splits, or a refusal naming why);
a PyTorch-shaped loop over the map-style dataset against pyarrow reading the
exported shards; and bad input, each with its one line and nothing half written.
"""

import math
import warnings

import numpy as np
import pytest

from bearing_sim_ros.cli import main
from bearing_sim_ros.datasets import splits as sp
from bearing_sim_ros.datasets.design import load_design
from bearing_sim_ros.datasets.engine import run_design
from bearing_sim_ros.datasets.windows import (WindowDataset, WindowError, normalise,
                                              transform)

from conftest import ROOT

pytestmark = pytest.mark.slow

CLEAN = ROOT / "config" / "cwru_6205_de_12k.yaml"


def make(tmp_path, name, text):
    design = tmp_path / f"{name}.yaml"
    design.write_text(text)
    out = tmp_path / name
    summary = run_design(load_design(design), out, workers=2, progress=False)
    assert summary.failed == 0
    return out


@pytest.fixture(scope="module")
def thousand(tmp_path_factory):
    """1,000 runs of 2,400 samples (0.2 s at 12 kHz): two windows of 1024 each."""
    return make(tmp_path_factory.mktemp("w"), "thousand", f"""
base: {CLEAN}
duration: 0.2
format: npz
channels: [right/accel, shaft/speed, shaft/angle]
seed: 7
repeats: 125
grid:
  fault.type: [none, inner, outer, ball]
  speed.initial: [150.0, 190.0]
random:
  installation.seed: {{integers: [0, 2147483647]}}
split: {{fractions: {{train: 0.5, val: 0.25, test: 0.25}}}}
""")


def test_a_thousand_runs_give_exactly_their_windows_each_equal_to_its_samples(thousand):
    ds = WindowDataset(thousand, length=1024, hop=1024, channels=("right/accel.y", "shaft/speed"))
    assert len(ds.runs) == 1000 and len(ds) == 2000
    seen, files = {}, {}
    for i in range(len(ds)):
        x, labels = ds[i]
        run, s0 = ds.window(i)
        assert (labels["run_id"], labels["start_sample"]) == (run, s0)
        seen.setdefault(run, []).append(s0)
        assert x.dtype == np.float32 and x.shape == (2, 1024)
        if run not in files:          # against the file itself, read whole with numpy
            with np.load(thousand / "runs" / f"{run}.npz") as f:
                files = {run: (f["right/accel"][:, 1], f["shaft/speed"][:])}
        acc, speed = files[run]
        want = np.stack([acc[s0:s0 + 1024], speed[s0:s0 + 1024]]).astype(np.float32)
        np.testing.assert_array_equal(x, want)
    assert all(v == [0, 1024] for v in seen.values())
    # A hop of 512 gives three per run, overlapping, all in the run's own split.
    half = WindowDataset(thousand, length=1024, hop=512, split="test")
    assert len(half) == 3 * len(half.runs)
    assert {half[i][1]["split"] for i in range(0, len(half), 50)} == {"test"}


def test_the_labels_carry_the_run_and_the_fault_at_the_windows_speed(thousand):
    ds = WindowDataset(thousand, length=1024)
    x, lab = next(lab for lab in (ds[i] for i in range(len(ds))) if lab[1]["fault.type"] == "outer")
    assert lab["fault.location"] == "right" and lab["fault.present"]
    assert lab["installation.seed"] >= 0
    assert lab["bpfo_hz"] == pytest.approx(lab["f_r_hz"] * 3.585, rel=2e-3)
    assert lab["f_r_hz"] == pytest.approx(lab["speed_rad_s"] / (2 * math.pi))


def test_each_normalisation_gives_its_exact_values():
    w = np.array([[0.0, 1.0, 2.0, 3.0], [5.0, 5.0, 5.0, 5.0]])
    np.testing.assert_allclose(normalise(w, "0-1")[0], [0, 1 / 3, 2 / 3, 1])
    np.testing.assert_allclose(normalise(w, "-1-1")[0], [-1, -1 / 3, 1 / 3, 1])
    np.testing.assert_allclose(normalise(w, "mean-std")[0], (w[0] - 1.5) / math.sqrt(1.25))
    for how in ("0-1", "-1-1", "mean-std"):
        np.testing.assert_array_equal(normalise(w, how)[1], 0.0)   # a constant channel
    np.testing.assert_array_equal(normalise(w, "none"), w)
    with pytest.raises(WindowError, match="normalise = 'z': one of none, 0-1, -1-1, mean-std"):
        normalise(w, "z")


def test_each_transform_puts_a_line_where_it_belongs():
    n = 1024
    t = np.arange(n)
    cos = np.cos(2 * np.pi * 64 * t / n)[None, :]
    f = transform(cos, "fft")
    assert f.shape == (1, 512) and f[0, 64] == pytest.approx(0.5) and f[0, 63] < 1e-12
    am = ((1 + 0.5 * np.cos(2 * np.pi * 8 * t / n)) * np.cos(2 * np.pi * 200 * t / n))[None, :]
    e = transform(am, "envelope")
    assert int(np.argmax(e[0, 1:])) + 1 == 8       # the modulation, not the carrier
    # In angle: a tone at 4 per revolution under a speed that doubles stays one line.
    angle = 2 * np.pi * (t / n * 8 + 4 * (t / n) ** 2)          # 8 to 16 revolutions' rate
    chirp = np.cos(4 * angle)[None, :]
    o = transform(chirp, "order", angle)
    spec = np.abs(np.fft.rfft(o[0]))
    revs = (angle[-1] - angle[0]) / (2 * np.pi)
    assert abs(int(np.argmax(spec)) - 4 * revs) <= 1
    assert spec.max() > 0.4 * n / 2


def _manifest(rng, n=60):
    rows = []
    for i in range(n):
        rows.append({"run_id": f"{i:05d}", "split": "train", "label": rng.choice(["none", "inner"]),
                     "installation.seed": int(rng.integers(0, 12)) if rng.random() < 0.9 else -1,
                     "speed.initial": float(rng.choice([150.0, 170.0, 190.0])),
                     "fault.diameter": float(rng.choice([1e-4, 3e-4, 5e-4]))})
    return rows


@pytest.mark.parametrize("seed", range(25))
def test_no_split_rule_puts_a_run_or_an_installation_in_two_splits(seed):
    rng = np.random.default_rng(seed)
    rows = _manifest(rng)
    rules = [sp.SplitRule("by_run", seed=seed),
             sp.SplitRule("by_installation", {"train": 0.6, "val": 0.2, "test": 0.2}, seed=seed),
             sp.SplitRule.parse("by_condition:speed.initial=150"),
             sp.SplitRule.parse("by_severity:5e-4")]
    for rule in rules:
        try:
            got = sp.assign(rows, rule)
        except sp.SplitError as exc:
            assert "installation.seed" in str(exc) and rule.name in str(exc)
            continue
        assert len(got) == len(rows)              # one split per run
        where = {}
        for row, s in zip(rows, got):
            if row["installation.seed"] >= 0:
                assert where.setdefault(row["installation.seed"], s) == s, rule
    # by_installation never needs to refuse, and holds installations out whole.
    got = sp.assign(rows, rules[1])
    assert {s for s in got} <= {"train", "val", "test"}


def _random_design(rng, tmp_path, k):
    """A design of random grid keys, values, repeats and installation drawing."""
    grid = {"fault.type": [str(v) for v in rng.choice(["none", "inner", "outer", "ball"],
                                                        size=int(rng.integers(1, 5)), replace=False)]}
    if rng.random() < 0.7:
        grid["speed.initial"] = sorted({float(v) for v in rng.choice([150.0, 170.0, 190.0],
                                                                     size=int(rng.integers(1, 4)))})
    if rng.random() < 0.6:
        grid["fault.diameter"] = sorted({float(v) for v in rng.choice([1e-4, 3e-4, 5e-4],
                                                                      size=int(rng.integers(1, 4)))})
    random = {}
    how = str(rng.choice(["grid", "drawn", "none"]))
    if how == "grid":
        grid["installation.seed"] = list(range(int(rng.integers(2, 6))))
    elif how == "drawn":
        random["installation.seed"] = {"integers": [0, 50]}     # few: collisions happen
    import yaml
    text = yaml.safe_dump({"base": str(CLEAN), "duration": 0.1, "seed": int(k),
                           "repeats": int(rng.integers(1, 4)), "grid": grid, "random": random,
                           "split": {"fractions": {"train": 0.6, "val": 0.2, "test": 0.2}}})
    path = tmp_path / f"random{k}.yaml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("seed", range(20))
def test_random_designs_never_share_a_run_or_an_installation_across_splits(seed, tmp_path):
    from bearing_sim_ros.datasets.design import DesignError
    rng = np.random.default_rng(100 + seed)
    try:
        design = load_design(_random_design(rng, tmp_path, seed))
    except DesignError as exc:                 # the design's own rule refused a shared bearing
        assert "installation" in str(exc)
        return
    rows = [{"run_id": r.run_id, "split": r.split, **r.overrides} for r in design.runs]
    rules = [sp.SplitRule("design"), sp.SplitRule("by_run", seed=seed),
             sp.SplitRule.parse("by_condition:fault.type=inner")]
    if any(r.get("installation.seed", -1) >= 0 for r in rows):
        rules.append(sp.SplitRule("by_installation", {"train": 0.5, "val": 0.25, "test": 0.25},
                                  seed=seed))
    if "fault.diameter" in rows[0]:
        rules.append(sp.SplitRule.parse(f"by_severity:{rows[0]['fault.diameter']}"))
    for rule in rules:
        try:
            got = sp.assign(rows, rule)
        except sp.SplitError as exc:
            assert "installation.seed" in str(exc) or "no run has" in str(exc), exc
            continue
        where = {}
        for row, s in zip(rows, got):
            assert where.setdefault(("run", row["run_id"]), s) == s
            if row.get("installation.seed", -1) >= 0:
                assert where.setdefault(("inst", row["installation.seed"]), s) == s, rule


def test_a_rule_that_would_split_an_installation_is_refused():
    rows = [{"run_id": "a", "split": "train", "installation.seed": 3, "speed.initial": 150.0},
            {"run_id": "b", "split": "train", "installation.seed": 3, "speed.initial": 190.0}]
    with pytest.raises(sp.SplitError, match="installation.seed 3 would be in train and test"):
        sp.assign(rows, sp.SplitRule.parse("by_condition:speed.initial=190"))


def test_the_leaky_rule_exists_only_by_name_and_says_so(thousand):
    with pytest.warns(sp.LeakWarning, match="inflated"):
        rule = sp.SplitRule.parse("leaky_random_windows:test=0.3")
    with pytest.raises(sp.SplitError, match="splits windows, not runs"):
        sp.assign([], rule)
    with pytest.raises(sp.SplitError, match="one of design, by_run"):
        sp.SplitRule.parse("random")
    ds = WindowDataset(thousand, length=1024, hop=512, rule=rule)
    runs = {}
    for i in range(0, len(ds)):
        runs.setdefault(ds.window(i)[0], set()).add(str(ds._window_split[i]))
    assert sum(len(v) > 1 for v in runs.values()) > 500       # it leaks, as it says


def test_a_torch_shaped_loop_and_pyarrow_on_the_shards_see_the_same_windows(thousand, tmp_path):
    import pyarrow.parquet as pq

    ds = WindowDataset(thousand, length=1024, split="val", normalise="mean-std",
                       channels=("right/accel.y",))

    def loader(dataset, batch_size):          # what torch.utils.data.DataLoader does
        for start in range(0, len(dataset), batch_size):
            items = [dataset[i] for i in range(start, min(start + batch_size, len(dataset)))]
            yield np.stack([x for x, _ in items]), {k: [lab[k] for _, lab in items]
                                                    for k in items[0][1]}
    batches = list(loader(ds, 64))
    xs = np.concatenate([b[0] for b in batches])
    keys = [(r, s) for b in batches for r, s in zip(b[1]["run_id"], b[1]["start_sample"])]
    assert xs.shape == (len(ds), 1, 1024)
    out = tmp_path / "pq"
    assert main(["dataset", "export", str(thousand), "--windows", "1024", "--format", "parquet",
                 "--out", str(out), "--normalise", "mean-std", "-q"]) == 0
    table = pq.read_table(out / "val")
    assert table.num_rows == len(ds)
    rows = {(r, s): i for i, (r, s) in enumerate(zip(table.column("run_id").to_pylist(),
                                                       table.column("start_sample").to_pylist()))}
    samples = table.column("samples").to_pylist()
    kinds = table.column("fault.type").to_pylist()
    for j, key in enumerate(keys):
        i = rows[key]
        np.testing.assert_array_equal(np.asarray(samples[i], dtype=np.float32), xs[j, 0])
        assert kinds[i] == batches[j // 64][1]["fault.type"][j % 64]
    meta = pq.ParquetFile(next((out / "val").glob("*.parquet"))).metadata
    assert meta.num_row_groups >= 1


def test_the_audit_prints_the_table_and_flags_a_leak(thousand, capsys):
    assert main(["dataset", "check", str(thousand), "--windows", "1024"]) == 0
    text = capsys.readouterr().out
    assert "no run and no installation is in two splits" in text
    assert all(s in text for s in ("train", "val", "test"))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        assert main(["dataset", "check", str(thousand), "--windows", "1024", "--hop", "512",
                     "--split", "leaky_random_windows"]) == 1
    out = capsys.readouterr()
    assert "LEAK:" in out.out and "inflated" in out.err


def test_bad_input_is_one_line_and_leaves_nothing(thousand, tmp_path, capsys, monkeypatch):
    out = tmp_path / "shards"
    for args, message in (
            (["--windows", "4096"], "length = 4096: longer than run"),
            (["--windows", "1024", "--channels", "right/speed"], "channel 'right/speed'"),
            (["--windows", "1024", "--split", "by_condition:load=3"],
             "'load' is not a column of the manifest")):
        assert main(["dataset", "export", str(thousand), "--out", str(out)] + args) == 2
        err = capsys.readouterr().err
        assert message in err and "Traceback" not in err and len(err.strip().splitlines()) == 1
        assert not out.exists()
    import bearing_sim_ros
    monkeypatch.setattr(bearing_sim_ros, "__version__", "9.9.0")
    assert main(["dataset", "export", str(thousand), "--out", str(out), "--windows", "1024"]) == 2
    err = capsys.readouterr().err
    assert "made by bearing_sim_ros 0.1" in err and "this is 9.9.0" in err
    assert not out.exists()
    assert main(["dataset", "check", str(tmp_path)]) == 2
    assert "no manifest.parquet" in capsys.readouterr().err


def test_progress_written_to_a_log_is_plain_lines(tmp_path, capsys):
    """On a terminal a bar; to a file or a pipe (here: captured), a plain line every few
    seconds and at the end, never a carriage return per run."""
    design = tmp_path / "log.yaml"
    design.write_text(f"""
base: {CLEAN}
duration: 0.1
format: npz
seed: 3
repeats: 4
grid:
  fault.type: [none, inner]
split: {{fractions: {{train: 0.5, test: 0.5}}}}
""")
    run_design(load_design(design), tmp_path / "ds", workers=1, progress=True)
    err = capsys.readouterr().err
    assert "\r" not in err
    assert "ds: 8 of 8 runs" in err.splitlines()[-1]
