"""The offline ``bearing-sim`` command."""

import subprocess
import sys

import numpy as np
import pytest

from bearing_sim_ros import cli

from conftest import PAPER
from timing import bound


def run_cli(*args):
    return subprocess.run([sys.executable, "-m", "bearing_sim_ros.cli", *args],
                          capture_output=True, text=True, timeout=bound(300))


def test_frequencies_prints_corrected_table():
    res = run_cli("frequencies", "--config", str(PAPER))
    assert res.returncode == 0, res.stderr
    rows = {line.split()[0]: line.split() for line in res.stdout.splitlines() if line.strip()}
    assert rows["BPFI"][1:3] == ["4.9154", "234.692"]
    assert rows["BPFO"][1:3] == ["3.0846", "147.280"]
    assert rows["FTF"][1:3] == ["0.3856", "18.410"]
    assert rows["2xBSF"][2] == "197.713"


def test_frequencies_follow_set_and_speed():
    res = run_cli("frequencies", "--config", str(PAPER), "--set", "speed.initial=200")
    assert "156.462" in res.stdout
    res = run_cli("frequencies", "--config", str(PAPER), "--speed", "400")
    assert "312.923" in res.stdout


def test_simulate_writes_documented_npz_and_plot(tmp_path):
    out, fig = tmp_path / "run.npz", tmp_path / "fig.png"
    code = cli.main(["simulate", "--config", str(PAPER), "--duration", "0.5", "--quiet",
                     "--set", "sensor.noise_stddev=0.1", "speed.initial=250",
                     "--set", "sensor.seed=5", "--out", str(out), "--plot", str(fig)])
    assert code == 0
    with np.load(out) as z:
        n = 24000
        assert z["t"].shape == (n,) and z["t"][1] == pytest.approx(1 / 48000)
        for b in ("left", "right"):
            for ch in ("accel", "velocity", "displacement"):
                assert z[f"{b}/{ch}"].shape == (n, 2)
        assert z["shaft/speed"][0] == 250.0 and z["shaft/angle"].shape == (n,)
        assert "noise_stddev: 0.1" in str(z["config"])
    assert fig.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and fig.stat().st_size > 20000
    assert sorted(p.name for p in tmp_path.iterdir()) == ["fig.png", "run.npz"]


def test_sample_rate_option(tmp_path):
    out = tmp_path / "r.npz"
    assert cli.main(["simulate", "--config", str(PAPER), "-d", "0.1", "-q",
                     "--sample-rate", "96000", "--out", str(out)]) == 0
    with np.load(out) as z:
        assert z["t"].size == 9600


@pytest.mark.parametrize("args,message", [
    (["--set", "rotor.disk_mass=-3"], "rotor.disk_mass = -3"),
    (["--set", "rotor.dsk_mass=3"], "did you mean 'rotor.disk_mass'"),
    (["--set", "nonsense"], "expected key=value"),
    (["--duration", "nan"], "--duration nan"),
    (["--set", "fault.diameter=abc"], "error: --set fault.diameter=abc: fault.diameter = 'abc'"),
    (["--set", "speed.max=100"], "--set speed.max=100: speed.initial = 300.0: must be <="),
    # The linear check at load time: the stiffest mode and the step it needs.
    (["--set", "rotor.shaft_stiffness=1e12"],
     "stiffest mode (right bearing y and left bearing y, 8.894e+04 Hz"),
    (["--set", "rotor.shaft_stiffness=1e12"], "largest stable sampling.max_step is 5.06e-06 s"),
    (["--set", "bearing.contact_stiffness=1e3"],
     "bearing.contact_stiffness = 1000.0: too soft to carry the static load"),
    (["--set", "bearing.contact_stiffness=1e16"], "the largest stable sampling.max_step is"),
    # Passes the linear check, leaves the model's range once it runs.
    (["--set", "rotor.eccentricity=1e-3", "speed.initial=1000"], "integration diverged"),
])
def test_bad_input_exit_2_and_nothing_written(tmp_path, args, message):
    out = tmp_path / "run.npz"
    base = ["simulate", "--config", str(PAPER), "--out", str(out), "-q"]
    if "--duration" not in args:
        base += ["--duration", "0.1"]
    res = run_cli(*base, *args)
    assert res.returncode == 2
    assert message in res.stderr and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert str(PAPER) not in res.stderr or "--set" not in " ".join(args)
    assert list(tmp_path.iterdir()) == []


def test_divergence_finalises_the_recording(tmp_path):
    """A run that leaves the model's range mid-way: one line, exit 2, a readable bag."""
    from rosbags.highlevel import AnyReader

    scenario = tmp_path / "kick.yaml"
    scenario.write_text("events:\n  - {at: 0.2, unbalance: 1.0e-3}\n")
    bag = tmp_path / "bag"
    res = run_cli("simulate", "--config", str(PAPER), "-d", "1", "-q", "--set",
                  "speed.initial=1000", "--scenario", str(scenario), "--record", str(bag))
    assert res.returncode == 2, res.stderr
    assert "integration diverged" in res.stderr and "finalised" in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr
    with AnyReader([bag]) as reader:
        accel = [c for c in reader.connections if c.topic == "/bearing_sim/right/accel"]
        n = sum(1 for _ in reader.messages(connections=accel))
    assert n == 10     # the 0.2 s before the kick, in blocks of 20 ms


def test_unwritable_output_is_refused_before_simulating(tmp_path):
    res = run_cli("simulate", "--config", str(PAPER), "-d", "0.1", "-q",
                  "--out", str(tmp_path / "no" / "such" / "dir" / "r.npz"))
    assert res.returncode == 2 and "cannot write" in res.stderr


def test_interrupt_leaves_no_partial_file(tmp_path, monkeypatch):
    from bearing_sim_ros.rig import session as simulation

    real = simulation.Session.advance
    calls = {"n": 0}

    def interrupted(self, n=None):
        calls["n"] += 1
        if calls["n"] == 5:
            raise KeyboardInterrupt
        return real(self, n)

    monkeypatch.setattr(simulation.Session, "advance", interrupted)
    out = tmp_path / "run.npz"
    assert cli.main(["simulate", "--config", str(PAPER), "-d", "1", "-q", "--out",
                     str(out)]) == 130
    assert list(tmp_path.iterdir()) == []


def test_simulate_out_loads_nothing_it_does_not_use(tmp_path):
    """``simulate --out`` is the researcher's loop: it writes the NPZ without loading the
    message stream, the recorder (mcap), rerun, scipy.signal or the dataset engine."""
    out = tmp_path / "run.npz"
    code = ("import sys\n"
            "from bearing_sim_ros import cli\n"
            f"assert cli.main(['simulate', '-d', '0.1', '-q', '--out', {str(out)!r}]) == 0\n"
            "print(sorted(m for m in ('bearing_sim_ros.io.messages', 'bearing_sim_ros.io.recorder',"
            " 'mcap', 'rerun', 'scipy.signal', 'dask') if m in sys.modules))\n")
    run = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert run.stdout.strip() == "[]", run.stdout + run.stderr
    assert np.load(out)["right/accel"].shape == (4800, 2)
