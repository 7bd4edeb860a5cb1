"""Real CWRU records against the rig's realistic preset, as anyone who plots them sees them.

    .venv/bin/python benchmarks/compare_signals.py --real DIR [--config PRESET] [--seconds 4]

For each real record the rig runs the same class (fault type and size, the
outer race at the record's position) at the record's measured speed, on the
typical installation (the one the calibration fits; ``--installation``), and the right bearing's
accelerometer (y, the housing sensor) is compared with the record: per class,
the median RMS (g), excess kurtosis and share of the power in each band
(``bearing_sim_ros.diagnosis.signal_stats``), real / rig.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from bearing_sim_ros import load_config  # noqa: E402
from bearing_sim_ros.diagnosis.diagnosability.benchmark import INSTALLATIONS, SIZES  # noqa: E402
from bearing_sim_ros.diagnosis.calibrate import simulate_like  # noqa: E402
from bearing_sim_ros.diagnosis.signal_stats import (class_medians, format_table,  # noqa: E402
                                                    signal_stats)
from bearing_sim_ros.io.recordings import read_directory  # noqa: E402

def rig_stats(config, record, seconds: float, seed: int):
    """The rig's run of the record's class at its speed (calibrate.simulate_like)."""
    if seed == -2:      # one installation per class, as benchmark-diagnosability draws them
        size = min(SIZES, key=lambda s: abs(s - record.diameter)) if record.fault != "none" else 0.0
        seed = INSTALLATIONS[(record.fault, size)]
    return signal_stats(simulate_like(config, record, seconds, seed=seed), cfg_rate(config))


def cfg_rate(config) -> float:
    return float(config.sampling.rate)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--real", required=True, metavar="DIR")
    parser.add_argument("--config", default=str(ROOT / "config" / "cwru_realistic_12k.yaml"))
    parser.add_argument("--seconds", type=float, default=4.0)
    parser.add_argument("--installation", type=int, default=-1, metavar="SEED",
                        help="installation.seed of every rig run (-1: the typical installation, "
                             "the one calibrated; -2: benchmark-diagnosability's per class)")
    args = parser.parse_args()
    records, skipped = read_directory(args.real)
    for line in skipped:
        print(f"skipped {line}", file=sys.stderr)
    config = load_config(args.config)
    real = class_medians((r.label, signal_stats(r.signal, r.sample_rate)) for r in records)
    rig = class_medians((r.label, rig_stats(config, r, args.seconds, args.installation)) for r in records)
    print(f"{len(records)} real records in {args.real}; rig: {args.config}, {args.seconds:g} s "
          "per record")
    print(format_table(real, rig))


if __name__ == "__main__":
    main()
