"""ROS 1 adapters: a real Baxter (its SDK topics) and an OpenNI skeleton tracker (``/tf``).

Nothing here is imported by the rest of the app unless ``--robot ros`` or
``--tracker ros`` is chosen: ROS is optional (``make ros`` installs Debian's
ROS 1 Python packages and makes them visible to the project's environment).
rospy is imported only inside this package, so untyped ROS messages stop here.

- :mod:`app.ros.install`: is ROS there, and what to install when it is not.
- :mod:`app.ros.settings`: master URI and own address (env or options); one node per process.
- :mod:`app.ros.messages`: Baxter's message types, generated with genpy into the cache.
- :mod:`app.ros.baxter`: one interface per robot concern (joint states, limb, enable, display).
- :mod:`app.ros.robot_side`: :class:`RosBaxter`, the engine's ``RobotSide`` on those interfaces.
- :mod:`app.ros.tracker`: :class:`OpenNiTfSource`, OpenNI ``/tf`` frames as skeleton frames.
- :mod:`app.ros.master`: a rosmaster of our own (tests, the benchmark) and the master watch.
- :mod:`app.ros.standin`, :mod:`app.ros.tf_replay`: Baxter's SDK topics and an OpenNI
  tracker played by separate processes, for tests and the benchmark without hardware.
"""
