"""
The paper's Fig. 3: a journal's velocity with an inner-race defect
===================================================================

The paper's case (``config/paper_jis6306.yaml``: the JIS 6306 rig at 300 rad/s,
a 0.5 mm inner-race spall on the right bearing) run offline with
:class:`bearing_sim_ros.rig.session.Session`. The right journal's horizontal
velocity carries an impact each time a ball passes the defect, at the inner-race
defect frequency BPFI, modulated once per revolution as the defect turns through
the load zone. The grey lines mark the instants theory gives: one ball passing
every 1/BPFI seconds.
"""

import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from bearing_sim_ros import characteristic_frequencies, concatenate, load_config, Session

SHORT = os.environ.get("BEARING_SIM_EXAMPLES_SHORT") == "1"
ROOT = Path(__file__).resolve().parents[1] if "__file__" in globals() else Path.cwd().parent

config = load_config(ROOT / "config" / "paper_jis6306.yaml")
session = Session(config)
data = concatenate(session.run(0.3 if SHORT else 1.5))
t, v = data["t"], data["right/velocity"][:, 0]

b = config.bearing
f = characteristic_frequencies(config.speed.initial, b.pitch_diameter, b.ball_diameter,
                               b.ball_count, b.contact_angle)
print(f"BPFI = {f.bpfi:.2f} Hz, f_R = {f.shaft:.2f} Hz: {f.bpfi / f.shaft:.3f} impacts a turn")

fig, (whole, zoom) = plt.subplots(2, 1, figsize=(8, 5.5), constrained_layout=True)
whole.plot(t, 1e3 * v, lw=0.5)
whole.set(xlabel="time (s)", ylabel="right journal velocity x (mm/s)",
          title="Inner-race defect, 300 rad/s (the paper's Fig. 3)")
span = (t >= 0.2) & (t < 0.2 + 3 / f.shaft)
zoom.plot(t[span], 1e3 * v[span], lw=0.7)
for k in np.arange(np.ceil(0.2 * f.bpfi), (0.2 + 3 / f.shaft) * f.bpfi):
    zoom.axvline(k / f.bpfi, color="0.8", lw=0.6, zorder=0)
zoom.set(xlabel="time (s)", ylabel="mm/s",
         title="Three revolutions: one impact each 1/BPFI (grey), stronger in the load zone")
plt.show()
