"""The gallery's examples run, each in its short mode, and each makes its figure.

``make docs`` runs them in full when it builds the gallery; here each runs in a
fresh Python with ``BEARING_SIM_EXAMPLES_SHORT=1`` (shorter spans, the same
code), so an example cannot rot between docs builds. The classifier example
needs scikit-learn, a docs-only dependency (``requirements-docs.txt``).
"""

import os
import subprocess
import sys

import pytest

from conftest import ROOT
from timing import bound

EXAMPLES = sorted((ROOT / "examples").glob("plot_*.py"))
NEEDS = {"plot_dataset_classifier.py": "sklearn"}

# Runs the example as a script, with plt.show a no-op, then reports its figures.
RUNNER = """
import runpy, sys
import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
plt.show = lambda *a, **k: None
runpy.run_path(sys.argv[1], run_name="__main__")
figures = [plt.figure(n) for n in plt.get_fignums()]
print("FIGURES", len(figures), sum(len(f.axes) for f in figures))
"""


def test_there_are_at_least_six_examples_each_with_a_title():
    assert len(EXAMPLES) >= 6
    for path in EXAMPLES:
        doc = path.read_text().split('"""')[1].strip().splitlines()
        assert len(doc) > 2 and set(doc[1]) == {"="} and len(doc[1]) >= len(doc[0]), path


@pytest.mark.parametrize("path", EXAMPLES, ids=[p.name for p in EXAMPLES])
def test_the_example_runs_in_its_short_mode_and_draws(path, tmp_path):
    if path.name in NEEDS:
        pytest.importorskip(NEEDS[path.name])
    env = dict(os.environ, BEARING_SIM_EXAMPLES_SHORT="1", MPLBACKEND="Agg",
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    done = subprocess.run([sys.executable, "-c", RUNNER, str(path)], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=bound(240))
    assert done.returncode == 0, done.stderr[-3000:]
    figures, axes = map(int, done.stdout.split("FIGURES")[-1].split())
    assert figures >= 1 and axes >= 1, done.stdout
