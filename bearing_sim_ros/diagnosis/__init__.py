"""Room ``diagnosis``: detectors, and how well they do on the rig and on real machines.

``detector`` (the reference envelope detector), ``detector_bench`` (its benchmark
on the rig's grids, ``bearing-sim benchmark-detector``), and ``diagnosability``
(Smith & Randall's CWRU benchmark run on the rig, and the raw-envelope baseline).

May import: ``physics``, ``dsp``, ``io``, ``rig``, ``datasets`` (the benchmarks run
their grids on the dataset engine).
"""


def __getattr__(name):
    # ``bearing_sim_ros.diagnosis`` was the detector's module in 0.1.
    import importlib
    import warnings

    detector = importlib.import_module(f"{__name__}.detector")
    if name.startswith("__") or not hasattr(detector, name):
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    warnings.warn(f"bearing_sim_ros.diagnosis.{name} moved to "
                  f"bearing_sim_ros.diagnosis.detector.{name}; the old path goes in 0.2",
                  DeprecationWarning, stacklevel=2)
    return getattr(detector, name)
