"""
The rig in 3D: frames and markers
=================================

With ``markers: true`` the rig publishes a ``visualization_msgs/MarkerArray`` on
``~/markers`` five times a simulated second, and every recording starts with its
frames on ``/tf_static``. RViz and Foxglove's 3D panel draw them as they come;
this script draws the same messages with matplotlib, placing each marker in the
``rig`` frame through the transforms of ``/tf_static``, exactly as a viewer does.

The paper's rig turns with an inner-race defect on the right bearing (red, on
the inner ring) and a defective ball on the left one. The balls sit at the cage
angle, the inner rings and the green journal orbits move with the journals'
displacement magnified by ``geometry.orbit_scale`` (1000 here), and the yellow
arrow on the disk turns with the shaft.
"""

import os

import matplotlib.pyplot as plt
import numpy as np

from bearing_sim_ros import load_config, Rig
from bearing_sim_ros.io import scene

try:
    from pathlib import Path
    ROOT = Path(__file__).resolve().parents[1]
except NameError:                     # sphinx-gallery runs it without __file__
    ROOT = Path.cwd().parent

SHORT = os.environ.get("BEARING_SIM_EXAMPLES_SHORT") == "1"

config = load_config(ROOT / "config" / "paper_jis6306.yaml", {
    "markers": True, "fault.additional": ["ball left 6e-4 ball=2"]})
rig = Rig(config)
arrays = []
while rig.session.time < (0.45 if SHORT else 1.05):
    block, messages = rig.step()
    arrays += [m for m in messages if m.topic == "markers"]
frames = {t["child_frame_id"]: t["transform"]
          for t in scene.tf_static(config).fields["transforms"]}


def to_rig(frame, points):
    """Points in ``frame`` -> the rig frame, by the /tf_static transform (q v q* + t)."""
    points = np.atleast_2d(points)
    if frame == "rig":
        return points
    tr, q = frames[frame]["translation"], frames[frame]["rotation"]
    u, w = np.array([q["x"], q["y"], q["z"]]), q["w"]
    turned = points + 2.0 * np.cross(u, np.cross(u, points) + w * points)
    return turned + [tr["x"], tr["y"], tr["z"]]


def cylinder(ax, marker, color):
    """A CYLINDER marker (axis along its own z) as a wire of circles."""
    p, s = marker["pose"]["position"], marker["scale"]
    a = np.linspace(0, 2 * np.pi, 40)
    for z in np.linspace(-0.5, 0.5, 5) * s["z"]:
        ring = np.column_stack([p["x"] + 0.5 * s["x"] * np.cos(a),
                                p["y"] + 0.5 * s["y"] * np.sin(a), np.full_like(a, p["z"] + z)])
        ax.plot(*to_rig(marker["header"]["frame_id"], ring).T, color=color, lw=0.6)


last = arrays[-1].fields["markers"]
fig = plt.figure(figsize=(11, 5.5), constrained_layout=True)
ax = fig.add_subplot(1, 2, 1, projection="3d")
for mk in last:
    frame, kind = mk["header"]["frame_id"], mk["type"]
    rgba = tuple(mk["color"][c] for c in "rgba")
    if kind == scene.CYLINDER:
        cylinder(ax, mk, rgba)
    elif kind == scene.LINE_STRIP:
        ax.plot(*to_rig(frame, mk["points"]).T, color=rgba,
                lw=1.6 if "orbit" in mk["ns"] else 1.0)
    elif kind == scene.SPHERE_LIST:
        colors = [tuple(c[k] for k in "rgba") for c in mk["colors"]] or rgba
        ax.scatter(*to_rig(frame, mk["points"]).T, s=60, c=colors, depthshade=False)
    elif kind == scene.SPHERE:
        p = mk["pose"]["position"]
        ax.scatter(*to_rig(frame, [p["x"], p["y"], p["z"]]).T, s=110, c=[rgba], marker="*",
                   depthshade=False)
    elif kind == scene.ARROW and mk["points"].size:
        ax.plot(*to_rig(frame, mk["points"]).T, color=rgba, lw=2.5)
for name, t in frames.items():
    origin = np.array([t["translation"][k] for k in "xyz"])
    ax.text(*(origin + [0, 0, 0.2]), name, fontsize=8, ha="center")
ax.set(xlabel="rig x (m), along the shaft", ylabel="rig y (m)", zlabel="rig z (m), up",
       title=f"~/markers at t = {arrays[-1].time:.2f} s, placed by /tf_static")
ax.set_box_aspect((0.7, 0.45, 0.45))
ax.set_xlim(-0.1, 0.5)
ax.set_ylim(-0.2, 0.2)
ax.set_zlim(0.0, 0.35)
ax.view_init(elev=22, azim=-58)

# The right bearing seen along the shaft, in its own frame (model x, y): the same markers.
face = fig.add_subplot(1, 2, 2)
for mk in last:
    if mk["header"]["frame_id"] != "right_bearing":
        continue
    rgba = tuple(mk["color"][c] for c in "rgba")
    pts = np.asarray(mk["points"]) * 1e3
    if mk["type"] == scene.LINE_STRIP:
        face.plot(pts[:, 0], pts[:, 1], color=rgba, lw=1.6 if "orbit" in mk["ns"] else 1.0,
                  label=mk["ns"].split("/")[1].replace("_", " "))
    elif mk["type"] == scene.SPHERE_LIST:
        for (x, y, _), c in zip(pts, mk["colors"]):
            face.add_patch(plt.Circle((x, y), 0.5e3 * mk["scale"]["x"],
                                      color=tuple(c[k] for k in "rgba"), alpha=0.8))
    elif mk["type"] == scene.SPHERE:
        p = mk["pose"]["position"]
        face.plot(p["x"] * 1e3, p["y"] * 1e3, "*", color=rgba, ms=14, label="inner-race defect")
face.set_aspect("equal")
face.legend(loc="upper right", fontsize=8)
face.set(xlabel="right_bearing x (mm)", ylabel="right_bearing y (mm), up",
         title="right bearing along the shaft (orbit x 1000)")
plt.show()

print(f"{len(arrays)} marker arrays in {rig.session.time:.2f} s; the last holds "
      f"{len(last)} markers: " + ", ".join(sorted({m['ns'] for m in last if m['ns']})))
