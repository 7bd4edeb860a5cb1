"""
A run to failure: trends of a growing spall
===========================================

The healthy paper rig (``config/healthy_jis6306.yaml``) driven by the scenario
``scenarios/outer_growth.yaml``: an outer-race spall appears at 6 o'clock at 2 s
and grows from 0.1 to 1.5 mm over 12 s. :class:`bearing_sim_ros.rig.frontend.Rig` plays
the scenario block by block, and the ground truth says the defect's size at
every block. The accelerometer's RMS and kurtosis, computed per quarter second,
are the trends a condition monitor would plot. The kurtosis rises as soon as
impacts begin and falls again once they fill the signal, while the RMS keeps
growing with the spall: the classic pair of trends of a run to failure.
"""

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from scipy.stats import kurtosis

from bearing_sim_ros import load_config, load_scenario, Rig

SHORT = os.environ.get("BEARING_SIM_EXAMPLES_SHORT") == "1"
ROOT = Path(__file__).resolve().parents[1] if "__file__" in globals() else Path.cwd().parent
SECONDS = 4.0 if SHORT else 15.0

config = load_config(ROOT / "config" / "healthy_jis6306.yaml").with_overrides(
    {"sensor.noise_stddev": 0.05})
rig = Rig(config, scenario=load_scenario(ROOT / "scenarios" / "outer_growth.yaml"))
per = int(0.25 * config.sampling.block_rate)          # blocks per trend point
times, rms, kurt, size = [], [], [], []
chunk = []
while rig.session.time < SECONDS - 1e-9:
    block, _ = rig.step(messages=False)
    chunk.append(block["right/accel"][:, 1])
    if len(chunk) == per:
        x = np.concatenate(chunk)
        chunk = []
        faults = rig.session.ground_truth().faults
        times.append(rig.session.time)
        rms.append(np.sqrt(np.mean((x - x.mean()) ** 2)))
        kurt.append(kurtosis(x, fisher=False))
        size.append(1e3 * faults[0].defect.diameter if faults else 0.0)

fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True, constrained_layout=True)
for ax, y, label in zip(axes, (size, rms, kurt),
                        ("spall diameter (mm)", "RMS (m/s²)", "kurtosis")):
    ax.plot(times, y, marker=".", lw=1)
    ax.axvline(2.0, color="C3", ls="--", lw=0.8)
    ax.set_ylabel(label)
axes[0].set_title("Outer-race spall from 2 s (dashed), growing to 1.5 mm")
axes[-1].set_xlabel("time (s)")
plt.show()
