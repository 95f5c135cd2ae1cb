"""Bending templates (method.md §4–5): definitions, fabricability, similarity database, retrieval.

    from bendit.templates import get_template, load_database, best_matches
"""

from typing import Any

from .definition import THETA_BOUNDS, TemplateDef, TemplateError, load_template_file
from .expressions import Expression, ExpressionError
from .library import (
    GENERIC_NAME,
    fabricable_templates,
    get_template,
    load_user_templates,
    register_template,
    template_names,
    templates_registered,
    unregister_template,
)

__all__ = ["GENERIC_NAME", "THETA_BOUNDS", "Expression", "ExpressionError", "Match", "TemplateDef",
           "TemplateError", "best_matches", "fabricable_templates", "get_template", "load_database",
           "load_template_file", "load_user_templates", "register_template", "template_names",
           "templates_registered", "unregister_template"]


def __getattr__(name: str) -> Any:  # the database pulls in the native module: import it lazily
    if name in ("load_database", "Database", "build_database", "cache_dir", "database_path"):
        from . import database
        return getattr(database, name)
    if name in ("best_matches", "Match"):
        from . import retrieval
        return getattr(retrieval, name)
    raise AttributeError(name)
