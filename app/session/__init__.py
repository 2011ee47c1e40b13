"""The live session: world assembly, the episode recorder, commands and the runner (no viser)."""
