"""Chunking is invisible: any split of a run gives the same samples."""

import numpy as np

from bearing_sim_ros.rig.session import Session, concatenate

from conftest import paper_config


def run_in_blocks(cfg, sizes, commands=None):
    session = Session(cfg)
    blocks = []
    for i, n in enumerate(sizes):
        if commands and i in commands:
            commands[i](session)
        blocks.append(session.advance(n))
    return concatenate(blocks)


def assert_same(a, b, rtol=1e-12):
    for key in a:
        scale = max(np.max(np.abs(b[key])), 1e-300)
        assert np.max(np.abs(a[key] - b[key])) <= rtol * scale, key


def test_ten_blocks_equal_one_run():
    cfg = paper_config(sensor__noise_stddev=0.5, sensor__seed=7)
    one = run_in_blocks(cfg, [48000])
    ten = run_in_blocks(cfg, [4800] * 10)
    assert_same(ten, one)
    # In fact the split is bit-exact: per-sample arithmetic never sees block edges.
    assert all(np.array_equal(ten[k], one[k]) for k in one)


def test_irregular_blocks_through_a_speed_ramp():
    cfg = paper_config()
    sizes = [960, 1, 333, 5000, 7, 960 * 5]
    edges = np.cumsum([0] + sizes)
    ramp_at = edges[2]       # set-point given at a boundary both runs share
    a = run_in_blocks(cfg, sizes, {2: lambda s: s.set_speed(350.0)})
    b = run_in_blocks(cfg, [ramp_at, edges[-1] - ramp_at],
                      {1: lambda s: s.set_speed(350.0)})
    assert_same(a, b)
