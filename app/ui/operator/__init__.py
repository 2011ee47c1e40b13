"""The operator's console: live episodes, one panel per browser over the shared scene."""
