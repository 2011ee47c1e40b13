"""The episode browser and replay: one timeline and one scene per browser (``client.scene``)."""
