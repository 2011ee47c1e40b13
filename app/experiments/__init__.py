"""``python -m app simulate ...``: the paper's experiments on the simulated user (trials,
protocols, presets, case definitions) and their report."""
