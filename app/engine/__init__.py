"""The episode engine: Algorithms 1 and 2 of the paper as an explicit state machine."""
