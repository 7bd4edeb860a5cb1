"""Labelled datasets of many runs: designs, run planning, the Dask engine and the writers.

No ROS here. Dask is imported only by :mod:`.engine`, and only when a design
runs, so the node and ``simulate`` never pay for it.
"""
