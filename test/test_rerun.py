"""The rerun dashboard: .rrd contents read back, loopback-only serving, failing viewers."""

import socket

import numpy as np
import pytest

from bearing_sim_ros import cli
from bearing_sim_ros.io.rerun_sink import ENTITIES, SIGNALS, RerunError, RerunSink
from bearing_sim_ros.physics.kinematics import characteristic_frequencies
from bearing_sim_ros.rig.session import Session, concatenate

from conftest import PAPER, paper_config
from timing import bound


#: How an .rrd with rerun's footer ends (rerun-sdk 0.41: the footer's magic and version).
RRD_FOOTER_END = b"RRF2FOOT\x01\x00\x00\x00"


def read_rrd(path):
    import rerun as rr
    # Keep every object alive until the query has run (the reader's context lives in them).
    server = rr.server.Server(datasets={"d": [str(path)]})
    client = server.client()
    dataset = client.get_dataset("d")
    reader = dataset.reader(index="sim_time")
    table = reader.to_arrow_table()
    del reader, dataset, client, server
    return table


def tensor(cell):
    """A BarChart values/abscissa cell ([{'shape', 'names', 'buffer'}]) as an array."""
    return np.asarray(cell[0]["buffer"] if isinstance(cell, list) else cell["buffer"])


def column(table, entity, archetype, component):
    name = f"/{entity}:{archetype}:{component}"
    assert name in table.column_names, name
    return [v for v in table.column(name).to_pylist() if v is not None]


@pytest.fixture(scope="module")
def full_rate_rrd(tmp_path_factory):
    path = tmp_path_factory.mktemp("rrd") / "run.rrd"
    assert cli.main(["simulate", "--config", str(PAPER), "-d", "2.2", "-q", "--rrd", str(path),
                     "--rerun-decimation", "1", "--set", "sensor.noise_stddev=0.1"]) == 0
    return path, read_rrd(path)


def test_every_entity_is_logged(full_rate_rrd):
    _, table = full_rate_rrd
    paths = {c.split(":")[0].lstrip("/") for c in table.column_names if ":" in c}
    for entity in ENTITIES:
        assert any(p == entity or p.startswith(entity + "/") for p in paths), entity


def test_signals_match_the_session_sample_for_sample(full_rate_rrd):
    _, table = full_rate_rrd
    session = Session(paper_config(sensor__noise_stddev=0.1))
    truth = concatenate(session.run(2.2))
    # to_numpy keeps nanoseconds (to_pylist would round to Python's microseconds).
    times = table.column("sim_time").to_numpy().astype("timedelta64[ns]")
    has_signal = np.array([v is not None for v in
                           table.column("/signals/right/accel:Scalars:scalars").to_pylist()])
    for entity, (channel, scale, _) in SIGNALS.items():
        values = column(table, entity, "Scalars", "scalars")
        assert len(values) == truth["t"].size == 105600, entity
        np.testing.assert_allclose(np.array(values), truth[channel] * scale, rtol=1e-12,
                                   atol=0)
    t = times[has_signal].astype(float) * 1e-9
    assert t.min() == 0.0 and t.max() == pytest.approx(2.2 - 1 / 48000, abs=1e-9)
    np.testing.assert_allclose(t, truth["t"], atol=1e-9)
    # Per-block entities (speed, views) are stamped at the block's end, at most 2.2 s.
    assert times[~np.isnat(times)].astype(float).max() * 1e-9 == pytest.approx(2.2)


def test_spectrum_and_markers(full_rate_rrd):
    _, table = full_rate_rrd
    spectra = column(table, "spectrum/right_accel", "BarChart", "values")
    markers = column(table, "spectrum/markers", "BarChart", "abscissa")
    assert len(spectra) == 2                 # at t = 1 s and 2 s, once 1 s of data exists
    f = characteristic_frequencies(300.0, 0.052, 0.0119, 8, 0.0)
    assert np.allclose(tensor(markers[-1]), [f.shaft, f.ftf, f.bpfo, f.bpfi, f.two_bsf])
    freqs = tensor(column(table, "spectrum/right_accel", "BarChart", "abscissa")[-1])
    amps = tensor(spectra[-1])
    near = (freqs > f.bpfi - 2) & (freqs < f.bpfi + 2)
    floor = np.median(amps[(freqs > f.bpfi - 25) & (freqs < f.bpfi + 25)])
    assert amps[near].max() > 10 * floor     # the fault line stands out in the view


def test_decimated_counts_and_orbits(tmp_path):
    path = tmp_path / "dec.rrd"
    assert cli.main(["simulate", "--config", str(PAPER), "-d", "1", "-q", "--rrd",
                     str(path)]) == 0
    table = read_rrd(path)
    for entity in SIGNALS:
        assert len(column(table, entity, "Scalars", "scalars")) == 48000 // 8
    orbits = column(table, "orbits/right", "LineStrips2D", "strips")
    assert len(orbits) == 5                  # at 5 Hz of simulation time
    # Style is logged once, static, and joins every orbit and ball update.
    assert {tuple(v) for v in column(table, "orbits/right", "LineStrips2D", "labels")} == \
        {("right",)}
    balls = column(table, "bearing/right/balls", "Points2D", "positions")
    assert len(balls) == 5 and len(balls[0]) == 8
    radii = column(table, "bearing/right/balls", "Points2D", "radii")
    assert {tuple(np.round(r, 4)) for r in radii} == {(5.95,)}   # ball radius, mm
    texts = [t for cell in column(table, "events", "TextLog", "text") for t in cell]
    assert "rig started: inner fault 0.5 mm on the right bearing" in texts


def listening_addresses(port):
    out = set()
    for name in ("/proc/net/tcp", "/proc/net/tcp6"):
        try:
            lines = open(name).read().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            local, state = line.split()[1], line.split()[3]
            addr, p = local.rsplit(":", 1)
            if state == "0A" and int(p, 16) == port:
                out.add(addr)
    return out


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_serve_binds_loopback_only():
    grpc, web = free_port(), free_port()
    sink = RerunSink(paper_config(), "serve", port=grpc, web_port=web)
    try:
        session = Session(paper_config())
        for _ in range(10):
            sink.write(session.advance())
        for port in (grpc, web):
            addrs = listening_addresses(port)
            assert addrs == {"0100007F"}, (port, addrs)      # 127.0.0.1, nothing else
    finally:
        sink.close()
    assert listening_addresses(grpc) == set()                  # the server is gone


def test_bad_targets_are_clear_errors(tmp_path):
    with pytest.raises(RerunError, match="does not exist"):
        RerunSink(paper_config(), "save", str(tmp_path / "no" / "x.rrd"))
    with pytest.raises(RerunError, match="one of save, serve, connect"):
        RerunSink(paper_config(), "sideways")
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        with pytest.raises(RerunError, match="in use"):
            RerunSink(paper_config(), "serve", port=busy.getsockname()[1])


@pytest.mark.ros
def test_node_streams_on_when_the_viewer_is_missing_or_fails(tmp_path):
    from rig_harness import in_process_rig

    with in_process_rig(real_time_factor=5.0, rerun="connect",
                        rerun_target=f"rerun+http://127.0.0.1:{free_port()}/proxy") as (
            rig, probe, rec, spin):
        spin(lambda: rig.blocks_published >= 50)      # nobody listening: still streaming
        assert rig.viewer is None and "no rerun viewer at" in rig.viewer_error
    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        with in_process_rig(real_time_factor=5.0, rerun="serve",
                            rerun_port=busy.getsockname()[1]) as (rig, probe, rec, spin):
            spin(lambda: rig.blocks_published >= 20)
            assert rig.viewer is None and "in use" in rig.viewer_error


@pytest.mark.ros
def test_node_saves_the_dashboard(tmp_path):
    from rig_harness import in_process_rig

    path = tmp_path / "live.rrd"
    with in_process_rig(real_time_factor=5.0, rerun="save", rerun_target=str(path)) as (
            rig, probe, rec, spin):
        spin(lambda: rig.blocks_published >= 60)
    blocks = rig.blocks_published     # the pacing thread streams until the rig is closed
    table = read_rrd(path)
    n = len(column(table, "signals/right/accel", "Scalars", "scalars"))
    assert blocks * 960 // 8 - 960 <= n <= (blocks + 1) * 960 // 8
    # The node runs unbounded, so its file has no footer: the SDK would hold the footer's
    # manifest of every chunk in memory (2 to 4 MB per 1,000 blocks) until the end.
    assert not path.read_bytes().endswith(RRD_FOOTER_END)


def test_a_bounded_run_saves_the_footer(full_rate_rrd):
    # simulate ends, so its .rrd keeps rerun's footer (random access in the viewer).
    path, _ = full_rate_rrd
    assert path.read_bytes().endswith(RRD_FOOTER_END)


class SlowViewer:
    """Stands in for RerunSink: takes ``delay`` s to open, notes each block it gets."""

    delay = 0.0
    fail = False
    made: list = []

    def __init__(self, config, mode, target="", **kwargs):
        import time
        time.sleep(self.delay)
        if self.fail:
            raise RerunError("no viewer there (a stand-in)")
        self.url, self.web_url, self.path = "rerun+http://127.0.0.1:1/proxy", "", ""
        self.starts = []
        SlowViewer.made.append(self)

    def write(self, block, messages=None):
        self.starts.append(block.start)

    def close(self):
        pass


@pytest.mark.ros
@pytest.mark.parametrize("delay, wait, from_start", [(0.6, 10.0, True),
                                                     (bound(2.0), 0.3, False)])
def test_a_dashboard_asked_for_at_launch_gets_the_first_block(monkeypatch, delay, wait,
                                                              from_start):
    """The first block waits for a viewer being opened at launch (rerun's import and
    server start would otherwise compete with the first blocks' deadlines, and the view
    would miss the start), but only for STARTUP_WAIT: a hanging viewer never holds up
    the stream longer."""
    import time

    from bearing_sim_ros.io import rerun_sink
    from bearing_sim_ros.ros import pacing as node   # the pacing lives in pacing
    from rig_harness import in_process_rig

    monkeypatch.setattr(rerun_sink, "RerunSink", SlowViewer)
    monkeypatch.setattr(SlowViewer, "delay", delay)
    monkeypatch.setattr(SlowViewer, "made", [])
    monkeypatch.setattr(node, "STARTUP_WAIT", wait)
    with in_process_rig(real_time_factor=5.0, rerun="serve") as (rig, probe, rec, spin):
        started = time.monotonic()
        spin(lambda: rig.blocks_published >= 1)
        first = time.monotonic() - started
        spin(lambda: SlowViewer.made and len(SlowViewer.made[0].starts) >= 10)
    (viewer,) = SlowViewer.made
    if from_start:
        assert viewer.starts[0] == 0            # the view has the run from t = 0
        assert viewer.starts == [960 * k for k in range(len(viewer.starts))]
    else:
        assert first < wait + bound(0.5)        # streaming went on without the viewer
        assert viewer.starts[0] > 0             # which joined later, at a block boundary


@pytest.mark.ros
def test_a_viewer_that_opens_after_one_that_failed_keeps_the_rig_streaming(monkeypatch):
    """The node logs the failure as a warning and the later opening as info, both from
    the pacing thread. rclpy refuses a logging line whose severity changes (ValueError),
    which once stopped the stream at the second viewer."""
    from rclpy.parameter import Parameter

    from bearing_sim_ros.io import rerun_sink
    from rig_harness import in_process_rig
    from test_node import set_params

    monkeypatch.setattr(rerun_sink, "RerunSink", SlowViewer)
    monkeypatch.setattr(SlowViewer, "made", [])
    monkeypatch.setattr(SlowViewer, "fail", True)
    with in_process_rig(real_time_factor=5.0, rerun="serve") as (rig, probe, rec, spin):
        spin(lambda: rig.blocks_published >= 3 and "stand-in" in rig.viewer_error)
        monkeypatch.setattr(SlowViewer, "fail", False)
        (result,) = set_params(probe, spin, [Parameter("rerun_port", value=9871)])
        assert result.successful, result.reason
        spin(lambda: SlowViewer.made and len(SlowViewer.made[0].starts) >= 10)
        n = rig.blocks_published
        spin(lambda: rig.blocks_published >= n + 10)
        assert rig.integrator_error == ""              # the pacing thread lives on
