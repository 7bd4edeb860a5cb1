"""Room ``datasets``: labelled datasets of many runs.

Designs, run planning, the Dask engine and the writers.

No ROS here. Dask is imported only by :mod:`.engine`, and only when a design
runs, so the node and ``simulate`` never pay for it.

May import: ``physics``, ``dsp``, ``io``, ``rig``.
"""
