"""
Envelope spectra of inner-race, outer-race and ball faults
==========================================================

The CWRU-like preset (``config/cwru_6205_de_12k.yaml``: a 6205 drive-end bearing
sampled at 12 kHz, 1797 rpm) with each fault type in turn. The accelerometer is
band-passed, demodulated, and its envelope's spectrum taken
(:func:`bearing_sim_ros.dsp.analysis.envelope_spectrum`). Each fault shows its own
line family: BPFO for the outer race, BPFI with sidebands at f_R for the inner
race (the defect turns through the load zone), and twice the ball spin
frequency with sidebands at the cage frequency for a ball. The dashed lines
are where theory puts them.
"""

import os
from pathlib import Path

import matplotlib.pyplot as plt

from bearing_sim_ros.dsp.analysis import envelope_spectrum
from bearing_sim_ros import concatenate, load_config, Session

SHORT = os.environ.get("BEARING_SIM_EXAMPLES_SHORT") == "1"
ROOT = Path(__file__).resolve().parents[1] if "__file__" in globals() else Path.cwd().parent
SECONDS = 0.3 if SHORT else 1.5

base = load_config(ROOT / "config" / "cwru_6205_de_12k.yaml")
fig, axes = plt.subplots(3, 1, figsize=(8, 7), sharex=True, constrained_layout=True)
for ax, kind in zip(axes, ("outer", "inner", "ball")):
    session = Session(base.with_overrides({"fault.type": kind}))
    for _ in session.run(0.5):                          # let the start transient pass
        pass
    data = concatenate(session.run(SECONDS))
    fs = session.sample_rate
    spec = envelope_spectrum(data["right/accel"][:, 1], fs, band=(2000.0, 5000.0))
    f = session.ground_truth().frequencies
    line = {"outer": f.bpfo, "inner": f.bpfi, "ball": f.two_bsf}[kind]
    keep = spec.freqs <= 600
    ax.plot(spec.freqs[keep], spec.amplitude[keep], lw=0.8)
    for k in (1, 2, 3):
        if k * line <= 600:
            ax.axvline(k * line, ls="--", color="C3", lw=0.8)
    ax.set(ylabel="envelope (m/s²)", title=f"{kind} fault: lines at k × {line:.1f} Hz")
axes[-1].set_xlabel("frequency (Hz)")
plt.show()
