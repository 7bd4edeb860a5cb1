"""Behaviour the docs promise that the suite once let break (issue 15's survivors).

Each test measures the promise itself: the accelerometer's sensitivity, the Imu
anti-alias corner at 0.4 x imu_rate, and a lost block counted in the next
preamble and on /diagnostics.
"""

import math

import numpy as np
import pytest

from bearing_sim_ros.io.blocks import decode
from bearing_sim_ros.io.messages import Decimator
from bearing_sim_ros.ros.convert import diagnostic_values
from bearing_sim_ros.rig.session import Session

from conftest import paper_config


@pytest.mark.parametrize("sensitivity", [0.5, 1.0, 2.0])
def test_the_accelerometer_scales_by_its_sensitivity(sensitivity):
    block = Session(paper_config(sensor__sensitivity=sensitivity)).advance(2000)
    for b in ("left", "right"):
        assert np.allclose(block[f"{b}/accel"], sensitivity * block[f"{b}/accel_true"],
                           rtol=1e-12, atol=0.0)


def gain_db(dec: Decimator, fs: int, f: float) -> float:
    """Steady-state gain (dB) of the Imu path for a tone at ``f`` Hz."""
    n = 4 * fs
    t = np.arange(n) / fs
    _, y = dec.process(0, np.sin(2 * np.pi * f * t)[:, None].repeat(2, axis=1))
    tail = y[len(y) // 2:, 0]
    return 20 * math.log10(np.sqrt(2) * np.std(tail))


def test_the_imu_anti_alias_corner_is_at_0_4_of_its_rate():
    fs, rate = 48000, 1000.0
    dec = lambda: Decimator(fs, rate, 2)            # noqa: E731 - fresh filter state each
    assert gain_db(dec(), fs, 0.2 * rate) == pytest.approx(0.0, abs=0.1)
    assert gain_db(dec(), fs, 0.4 * rate) == pytest.approx(-3.0, abs=0.2)   # the corner
    # 8th order: about 48 dB per octave beyond it, so aliasing stays out.
    assert gain_db(dec(), fs, 0.45 * rate) < -7.0
    assert gain_db(dec(), fs, 0.8 * rate) < -45.0


@pytest.mark.ros
def test_a_lost_block_is_counted_in_the_next_preamble_and_on_diagnostics():
    """A publish that fails loses the block; the ones after it say so, and so does /diagnostics."""
    from rig_harness import in_process_rig

    with in_process_rig(real_time_factor=5.0) as (rig, probe, rec, spin):
        topic = "/bearing_sim/right/accel"
        spin(lambda: len(rec[topic]) >= 5)
        pub = rig._pubs["right/accel"]
        real = pub.publish
        state = {"failed": None}

        def fail_once(data):
            if state["failed"] is None:
                state["failed"] = rig.session.seq - 1          # the block being sent
                raise RuntimeError("injected: the middleware refused the message")
            return real(data)

        pub.publish = fail_once
        spin(lambda: state["failed"] is not None and
             any(decode(m).seq >= state["failed"] + 5 for m in rec[topic]))
        blocks = [decode(m) for m in rec[topic]]
        seqs = [b.seq for b in blocks]
        lost = state["failed"]
        assert lost not in seqs and lost - 1 in seqs and lost + 1 in seqs
        after = [b for b in blocks if b.seq > lost]
        before = [b for b in blocks if b.seq < lost]
        assert {b.dropped for b in before} == {0}
        assert {b.dropped for b in after} == {1}
        assert rig.dropped == 1
        rig.publish_diagnostics()
        spin(lambda: rec["/diagnostics"] and diagnostic_values(
            rec["/diagnostics"][-1].status[0])["dropped_blocks"] == "1")
