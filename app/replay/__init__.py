"""Past episodes read back: the replay loader, the episode commands, and MCAP export (no viser)."""
