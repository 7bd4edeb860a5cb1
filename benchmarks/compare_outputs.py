"""How far this tree's samples are from REV's: every channel, every fault type, a speed ramp.

    .venv/bin/python benchmarks/compare_outputs.py --against REV [--seconds 0.5]

Both trees run in one process (REV's package copied in under another name), on
numba's JIT, from the same config: the paper case with no fault, an outer-race,
an inner-race and a ball defect, and the realistic CWRU preset with every
realism mechanism on, each ramping from its initial speed up by 100 rad/s at the
config's acceleration for ``--seconds`` s. For each channel it prints the largest
difference over the run relative to that channel's peak, or "identical". A change
that is not bit-identical is held to 1e-12 of a channel's peak over 0.5 s
(issue 28); the system's own conditioning puts that scale at about 1e-12 over 3 s
(a 1-ulp change of the disk mass moves the lightly loaded left bearing's
acceleration that far).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))

from revision import revision_tree  # noqa: E402 - benchmarks/revision.py

CASES = [("paper, no fault", "paper_jis6306.yaml", {"fault.type": "none"}),
         ("paper, outer race", "paper_jis6306.yaml", {"fault.type": "outer"}),
         ("paper, inner race", "paper_jis6306.yaml", {"fault.type": "inner"}),
         ("paper, ball", "paper_jis6306.yaml", {"fault.type": "ball"}),
         ("CWRU realistic, inner race", "cwru_realistic_12k.yaml", {"fault.type": "inner"})]

SCRIPT = """
import importlib, json
import numpy as np
out = {{}}
for label, preset, overrides in {cases!r}:
    runs = []
    for pkg, tree in (("bearing_sim_ros", {root!r}), ({pkg!r}, {other!r})):
        config = importlib.import_module(pkg + ".config")
        simulation = importlib.import_module(pkg + ".simulation")
        session = simulation.Session(config.load_config(tree + "/config/" + preset, overrides))
        session.set_speed(session.speed + 100.0)
        runs.append(simulation.concatenate(session.run({seconds})))
    ours, theirs = runs
    rows = {{}}
    for name in sorted(set(ours) & set(theirs)):
        a, b = np.asarray(ours[name], float), np.asarray(theirs[name], float)
        if np.array_equal(a, b):
            rows[name] = 0.0
        else:
            peak = float(np.max(np.abs(b))) or 1.0
            rows[name] = float(np.max(np.abs(a - b))) / peak
    out[label] = rows
print(json.dumps(out))
"""


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--against", required=True, metavar="REV")
    p.add_argument("--seconds", type=float, default=0.5)
    a = p.parse_args()
    import json

    with revision_tree(a.against) as (other, label), tempfile.TemporaryDirectory() as tmp:
        pkg = f"bearing_sim_ros_{label}"
        shutil.copytree(other / "bearing_sim_ros", Path(tmp) / pkg,
                        ignore=shutil.ignore_patterns("*.so", "__pycache__"))
        script = SCRIPT.format(cases=CASES, root=str(ROOT), other=str(other), pkg=pkg,
                               seconds=a.seconds)
        env = dict(os.environ, PYTHONPATH=f"{ROOT}{os.pathsep}{tmp}", BEARING_SIM_NO_AOT="1")
        res = subprocess.run([sys.executable, "-c", script], cwd=tmp, env=env, check=True,
                             capture_output=True, text=True)
        table = json.loads(res.stdout.strip().splitlines()[-1])
    worst = 0.0
    print(f"this tree against {label}, {a.seconds:g} s ramping up 100 rad/s, largest "
          "difference / the channel's peak:")
    for case, rows in table.items():
        print(f"  {case}:")
        for name, d in rows.items():
            print(f"    {name:22s} {'identical' if d == 0.0 else f'{d:.2e}'}")
            worst = max(worst, d)
    print(f"worst: {'identical' if worst == 0.0 else f'{worst:.2e}'}")


if __name__ == "__main__":
    main()
