"""Widgets of the console's pages: texts of events, status and constraints; the algorithms' text."""
