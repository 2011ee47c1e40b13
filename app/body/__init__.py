"""The person's body as the robot sees it: the person model (``person``), body parts and their
state (``parts``), capsules and occupancy grids (``capsules``, ``occupancy``, ``voxel_columns``)."""
