"""Dressing tasks as templates of pose goals (paper section 3.2)."""

from app.tasks.loader import TASKS_DIR, list_templates, load_template, parse_template
from app.tasks.template import REFERENCES, Template, TemplateGoal, instantiate

__all__ = [
    "REFERENCES",
    "TASKS_DIR",
    "Template",
    "TemplateGoal",
    "instantiate",
    "list_templates",
    "load_template",
    "parse_template",
]
