"""Test code that cannot be a fixture: run by another process, or needed when a module is imported.

- ``sim.py``: the coarse simulated world; the crash test's child script builds it too
  (``tests/session/test_recorder_crash.py``), on the same lattice as the ``sim_world`` fixture.
- ``edit_race.py``: the function a spawned process runs (``tests/workspace/test_concurrency.py``);
  ``multiprocessing`` finds it by its module name.
- ``ros_scenarios.py``: a script run in a process of its own against a rosmaster (rospy allows
  one node per process; ``tests/ros/test_real_master.py``).
- ``frames.py``: the tracker's wire format and the recordings' folder, for ``parametrize``
  tables, which are built at import time, before any fixture exists.

Everything else the tests share is a fixture in a ``conftest.py``: ``tests/conftest.py`` for the
whole suite (the simulated world, a stored episode, people and their body states, the app in a
process of its own, Chromium), ``tests/<package>/conftest.py`` for one package's tests.
"""
