"""
A labelled dataset on Dask, and a classifier trained on it
==========================================================

A design (the same YAML that ``bearing-sim dataset`` reads) crosses four fault
classes with four speeds on the CWRU-like preset, three repeats each with random
sensor noise, and holds the slowest speed out for testing. The runs are made in
parallel on a local Dask cluster (loopback only) by
:func:`bearing_sim_ros.datasets.engine.run_design`, which writes one NPZ per run
and a manifest with every label. Three envelope features per run (the line
strength at BPFO, BPFI and 2×BSF, read from the manifest's frequencies) train
a random forest (scikit-learn, a docs-only dependency); its confusion matrix on
the held-out speed is the figure.
"""

import os
import tempfile
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from sklearn.ensemble import RandomForestClassifier  # a docs extra
from sklearn.metrics import ConfusionMatrixDisplay

from bearing_sim_ros.dsp.analysis import envelope_spectrum, line_snr
from bearing_sim_ros.datasets.design import loads_design
from bearing_sim_ros import run_design

SHORT = os.environ.get("BEARING_SIM_EXAMPLES_SHORT") == "1"
ROOT = Path(__file__).resolve().parents[1] if "__file__" in globals() else Path.cwd().parent

DESIGN = f"""
base: {ROOT / "config" / "cwru_6205_de_12k.yaml"}
duration: {0.3 if SHORT else 1.0}
format: npz
channels: [right/accel]
seed: 7
repeats: {1 if SHORT else 3}
grid:
  fault.type: [none, inner, outer, ball]
  speed.initial: [188.18, 185.56, 183.26, 181.16]
random:
  sensor.noise_stddev: {{uniform: [0.02, 0.2]}}
split: {{by: speed.initial, test: [181.16]}}
"""
CLASSES = ["none", "inner", "outer", "ball"]


def features(run, x, fs):
    """Line SNR (dB) at BPFO, BPFI and 2xBSF in the envelope spectrum of one run."""
    spec = envelope_spectrum(x[int(0.1 * fs):], fs, band=(2000.0, 5000.0))
    return [line_snr(spec, getattr(run, k)) for k in ("bpfo_hz", "bpfi_hz", "two_bsf_hz")]


def main():
    with tempfile.TemporaryDirectory() as out:
        design = loads_design(DESIGN, ROOT / "designs" / "example.yaml")
        run_design(design, out, workers=1 if SHORT else 2, progress=False)
        runs = pd.read_parquet(Path(out) / "manifest.parquet")
        X = np.array([features(r, np.load(Path(out) / r.file)["right/accel"][:, 1],
                               r.sample_rate_hz) for r in runs.itertuples()])
    print(f"{len(runs)} runs; train {sum(runs.split == 'train')}, test {sum(runs.split == 'test')}")

    train, test = (runs.split == "train").to_numpy(), (runs.split == "test").to_numpy()
    model = RandomForestClassifier(n_estimators=100, random_state=0)
    model.fit(X[train], runs.label[train])
    predicted = model.predict(X[test])
    accuracy = np.mean(predicted == runs.label[test].to_numpy())
    fig, ax = plt.subplots(figsize=(5, 4.5), constrained_layout=True)
    ConfusionMatrixDisplay.from_predictions(runs.label[test], predicted, labels=CLASSES, ax=ax,
                                            colorbar=False)
    ax.set_title(f"Held-out speed (1730 rpm): {100 * accuracy:.0f} % right")
    plt.show()


# Dask starts its workers as fresh processes, which import this file again: only
# the process that runs it as a script makes the dataset.
if __name__ == "__main__":
    main()
