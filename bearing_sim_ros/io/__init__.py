"""Room ``io``: what leaves the rig, and what is read back.

The block encoding and every message as plain fields (``blocks``, ``messages``,
``cdr``, ``scene``, ``ros_types``), the crash-safe rosbag2 MCAP recorder and its
reader (``recorder``, ``bag``), the rerun dashboard and its server
(``rerun_sink``, ``rerun_server``), and a sink on a writer thread (``sink_thread``).
A sink never takes a Node; each sink's library is imported lazily.

May import: ``physics``, ``dsp``. Not the rig room: sinks take a config and blocks.
"""
