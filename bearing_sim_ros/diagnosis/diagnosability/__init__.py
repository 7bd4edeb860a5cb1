"""How hard the rig's faults are to find: Smith & Randall's CWRU benchmark, run on the rig.

``methods`` holds the three diagnostic methods and the Y/P/N grade,
``benchmark`` runs the CWRU grid on a preset and prints its table beside the
published one (``bearing-sim benchmark-diagnosability``), and ``baseline`` is
the plain raw-envelope detector the reference detector is compared with.
"""
