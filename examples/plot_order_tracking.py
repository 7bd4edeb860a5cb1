"""
Order tracking through a speed ramp
===================================

A speed command ramps the paper's rig from 150 to 450 rad/s while an inner-race
defect strikes. In the time domain the defect frequency sweeps with the speed,
so an ordinary spectrum smears it. Resampled at equal steps of the shaft angle
(the rig publishes the angle, as an encoder would), the same signal's envelope
spectrum in *orders* (events per revolution) shows the defect at BPFI / f_R =
4.915 whatever the speed, with its harmonics and the sidebands one order either
side (the defect turns through the load zone once a revolution).
"""

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from scipy.signal import butter, hilbert, sosfiltfilt

from bearing_sim_ros import concatenate, frequency_ratios, load_config, Session

SHORT = os.environ.get("BEARING_SIM_EXAMPLES_SHORT") == "1"
ROOT = Path(__file__).resolve().parents[1] if "__file__" in globals() else Path.cwd().parent

config = load_config(ROOT / "config" / "paper_jis6306.yaml").with_overrides(
    {"speed.initial": 150.0, "speed.max_acceleration": 300.0 if SHORT else 100.0})
session = Session(config)
session.set_speed(450.0)
data = concatenate(session.run(1.0 if SHORT else 3.0))
fs = session.sample_rate
t, x = data["t"], data["right/accel"][:, 1]
angle, speed = data["shaft/angle"], data["shaft/speed"]

# Envelope of the resonance band, then resampled at equal shaft angles.
env = np.abs(hilbert(sosfiltfilt(butter(4, (2000, 12000), "bandpass", fs=fs, output="sos"), x)))
per_rev = 256
grid = np.arange(angle[0], angle[-1], 2 * np.pi / per_rev)
env_theta = np.interp(grid, angle, env)
env_theta -= env_theta.mean()
orders = np.fft.rfftfreq(grid.size, d=1.0 / per_rev)
amp = 2 * np.abs(np.fft.rfft(env_theta * np.hanning(grid.size))) / grid.size
env_t = env - env.mean()
freqs = np.fft.rfftfreq(t.size, d=1 / fs)
amp_t = 2 * np.abs(np.fft.rfft(env_t * np.hanning(t.size))) / t.size

b = config.bearing
bpfi_order = frequency_ratios(b.pitch_diameter, b.ball_diameter, b.ball_count,
                              b.contact_angle).bpfi
fig, (sp, fr, od) = plt.subplots(3, 1, figsize=(8, 8), constrained_layout=True)
sp.plot(t, speed, lw=1)
sp.set(xlabel="time (s)", ylabel="shaft speed (rad/s)", title="The speed ramp")
keep = freqs < 2500
fr.plot(freqs[keep], amp_t[keep], lw=0.6)
fr.set(xlabel="frequency (Hz)", ylabel="m/s²", title="Envelope spectrum in time: smeared")
keep = orders < 16
od.plot(orders[keep], amp[keep], lw=0.8)
for k in (1, 2, 3):
    od.axvline(k * bpfi_order, ls="--", color="C3", lw=0.8)
od.set(xlabel="order (events per revolution)", ylabel="m/s²",
       title=f"Envelope order spectrum: BPFI at {bpfi_order:.3f} (dashed), harmonics, ±1 sidebands")
plt.show()
