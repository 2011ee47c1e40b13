"""``python -m app bench ...``: the measured figures of the README (planning, feasible sets,
vision, stillness, replay, the screen, the UI, ROS), each a module with its own command."""
