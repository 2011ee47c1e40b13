"""The vision module (paper section 3.1): skeleton frames in, body parts and stops out.

Modules: ``frames`` (wire format, validation), ``joint_sets`` (Kinect v2 /
Azure Kinect -> OpenNI), ``camera`` (T_world_camera, projection),
``body_parts``, ``stop``, ``depth`` (depth image -> occupancy grid),
``pipeline`` (per-frame chain), ``watchdog``, ``sources`` (files, UDP,
WebSocket, recording), ``analyze`` (``python -m app vision analyze``). The
check of a request's expectation is ``app.expectation.verify_expectation``,
beside the expectation itself.
Submodules are imported where used; this package imports nothing heavy.
"""
