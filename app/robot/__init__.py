"""Baxter: its model and assets (``model``, ``assets``), inverse kinematics (``ik``, compiled Newton
steps in ``ik_newton``, seed tables in ``seeds`` and ``seed_tree``) and the collision model
(``collision``, compiled batch proofs in ``batch_fk``, ``batch_proofs``, ``above_person``,
``octree``, ``arm_spheres``). The compiled kernels are numba's: untyped for mypy, typed by numba."""
