"""
The reference detector in closed loop
=====================================

The rig runs healthy, an inner-race fault appears at a time the detector is not
told, and :class:`bearing_sim_ros.diagnosis.detector.EnvelopeDetector` (the algorithm
inside the ``envelope_detector`` node) judges each second of the accelerometer
as the blocks arrive. The ground truth says when the fault began, so the
detector's delay can be read off: it says ``inner`` once enough of its window
holds the fault. Top: the signal; bottom: each verdict's evidence
per fault family (mean line SNR, dB) against its threshold.
"""

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from bearing_sim_ros import EnvelopeDetector, load_config, Rig

SHORT = os.environ.get("BEARING_SIM_EXAMPLES_SHORT") == "1"
ROOT = Path(__file__).resolve().parents[1] if "__file__" in globals() else Path.cwd().parent
ONSET, SECONDS = (1.3, 3.0) if SHORT else (3.3, 7.0)

config = load_config(ROOT / "config" / "cwru_6205_de_12k.yaml").with_overrides(
    {"fault.type": "none", "sensor.noise_stddev": 0.05})
rig = Rig(config)
b = config.bearing
detector = EnvelopeDetector.for_bearing(b.pitch_diameter, b.ball_diameter, b.ball_count,
                                        b.contact_angle, rig.session.sample_rate)
t, x, verdicts = [], [], []
hop = int(0.25 * config.sampling.block_rate)            # judge every quarter second
while rig.session.time < SECONDS - 1e-9:
    if rig.session.time >= ONSET and rig.session.ground_truth().healthy:
        rig.apply(config.with_overrides({"fault.type": "inner"}))
    block, _ = rig.step(messages=False)
    y = block["right/accel"][:, 1]
    detector.push(block.t0, y, block["shaft/angle"][0], block["shaft/speed"][0])
    t.append(block.t), x.append(y)
    if block.seq % hop == hop - 1 and detector.ready:
        verdicts.append(detector.evaluate())

onset = rig.session.ground_truth().faults[0].onset
first = next(v for v in verdicts if v.kind == "inner")
print(f"onset {onset:.2f} s; first 'inner' for the window {first.t_start:.2f}-{first.t_end:.2f} s, "
      f"{first.t_end - onset:.2f} s of it after the onset")
fig, (sig, ev) = plt.subplots(2, 1, figsize=(8, 6), sharex=True, constrained_layout=True)
sig.plot(np.concatenate(t), np.concatenate(x), lw=0.3)
sig.set(ylabel="right accel y (m/s²)", title="Healthy, then an inner-race fault (dashed)")
ends = [v.t_end for v in verdicts]
for kind in ("inner", "outer", "ball"):
    ev.plot(ends, [v.scores.get(kind, np.nan) for v in verdicts], marker=".", label=kind)
ev.axhline(detector.line_threshold, color="0.5", lw=0.8, label="line threshold")
for ax in (sig, ev):
    ax.axvline(onset, color="C3", ls="--", lw=0.8)
ev.set(xlabel="end of the judged 1 s window (s)", ylabel="family evidence (dB)")
ev.legend(loc="upper left")
plt.show()
