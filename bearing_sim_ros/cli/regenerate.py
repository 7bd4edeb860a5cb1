"""``bearing-sim regenerate``: a recording made again from its embedded config and events."""

from __future__ import annotations

import sys

from .. import __version__
from ..physics.params import ParameterError
from .common import CliError, _open_recorder


def cmd_regenerate(args) -> int:
    """Re-run a recording from its embedded config and events into a new bag."""
    from ..rig.config import loads
    from ..io.bag import BagError, open_bag
    from ..io.recorder import RecorderError, check_record_path
    from ..rig.frontend import Rig, replay

    try:
        bag = open_bag(args.bag)
        first_topic = None
        first_log = None
        blocks = 0          # blocks recorded: messages on the first full-rate topic
        for m in bag.messages():
            if m.type == "std_msgs/msg/Float64MultiArray":
                if first_topic is None:
                    first_topic, first_log = m.topic, m.log_time
                blocks += m.topic == first_topic
    except BagError as exc:
        raise CliError(str(exc)) from None
    for line in bag.damage:
        print(f"bearing-sim: warning: {line}", file=sys.stderr)
    meta = bag.metadata
    if "config" not in meta:
        raise CliError(f"{args.bag}: no bearing_sim metadata record; not a recording of this rig")
    cfg = loads(meta["config"], source=f"{args.bag} (embedded config)")
    if meta.get("version") != __version__:
        print(f"bearing-sim: warning: recorded with bearing_sim_ros {meta.get('version')}, "
              f"regenerating with {__version__}", file=sys.stderr)
    if bag.cut:
        print(f"bearing-sim: warning: {bag.cut}; regenerating the {blocks} complete blocks",
              file=sys.stderr)
    n = cfg.sampling.block_size
    start = _recorded_start(args.bag, meta, cfg, first_log)
    total = start // n + blocks
    events = _recorded_events(args.bag, bag.events, total * n)
    try:
        check_record_path(args.out)
    except RecorderError as exc:
        raise CliError(str(exc)) from None
    node = meta.get("node", "/bearing_sim")
    scenario = None
    if meta.get("scenario"):
        from ..rig.scenario import loads_scenario
        scenario = loads_scenario(meta["scenario"], source=f"{args.bag} (embedded scenario)")
    rig = Rig(cfg, hardware_id=node, scenario=scenario)
    sink = _open_recorder(args.out, cfg, "regenerate", node=node, start_sample=start,
                          scenario=scenario)
    rig.listeners.append(sink.on_event)

    def on_block(block, messages):
        if block.start >= start:
            sink.write(block, messages)

    try:
        replay(rig, events, total, on_block)
    except (ValueError, KeyError, TypeError, ParameterError) as exc:
        sink.close()
        raise CliError(f"{args.bag}: a recorded event cannot be applied ({exc}); the events "
                       f"are damaged. {args.out} holds the blocks before it") from None
    sink.close()
    print(f"regenerated {blocks} blocks ({blocks * n / cfg.sampling.rate:g} s) from "
          f"{args.bag} into {args.out}", file=sys.stderr)
    return 0


def _recorded_start(bag, meta: dict, cfg, first_log) -> int:
    """The recording's first sample, checked against its first block's log time."""
    text = meta.get("start_sample", "0")
    try:
        start = int(text)
    except ValueError:
        start = -1
    block_s = cfg.sampling.block_size / cfg.sampling.rate
    if start < 0 or (first_log is not None and
                     abs(start / cfg.sampling.rate - first_log * 1e-9) > 1.5 * block_s):
        seen = f" (its first block is at {first_log * 1e-9:.3f} s)" if first_log is not None else ""
        raise CliError(f"{bag}: start_sample = {text[:40]!r} in the bearing_sim metadata is "
                       f"damaged{seen}; expected the sample of the first recorded block")
    return start


def _recorded_events(bag, events: list[dict], last_sample: int) -> list[dict]:
    """The recorded events, each checked for the fields replay needs."""
    from ..rig.frontend import EVENT_KINDS

    out = []
    for i, e in enumerate(events):
        try:
            sample = int(e.get("sample", ""))
        except ValueError:
            sample = -1
        if not (0 <= sample <= last_sample) or e.get("kind") not in EVENT_KINDS:
            raise CliError(f"{bag}: recorded event {i} is damaged ({str(e)[:120]}); expected a "
                           f"sample in 0..{last_sample} and a kind in {', '.join(EVENT_KINDS)}")
        out.append(e)
    return out
