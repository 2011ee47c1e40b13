"""Repositioning requests: planning them (paper section 3.4) and the words Baxter's screen shows."""
