"""Goal formulas: syntax (AST, parser, printer, queries), logic (normal forms, substitution,
entailed literals) and scene (id checks, region expansion). The names below are the package's
public vocabulary; import them from here."""

from sgplan.errors import GoalError, NormalFormTooLarge
from sgplan.goals.logic import (
    WORK_LIMIT,
    Clauses,
    Lit,
    entailed_literals,
    substitute,
    to_cnf,
    to_dnf,
    to_nnf,
)
from sgplan.goals.scene import check_goal, expand_regions, read_goal
from sgplan.goals.syntax import (
    MAX_DEPTH,
    PREDICATES,
    REGION_ATOMS,
    And,
    Atom,
    Formula,
    Imply,
    Not,
    Or,
    atoms_of,
    evaluate,
    format_goal,
    objects_of,
    parse_goal,
    places_of,
    safe,
    visited,
)

__all__ = [
    "MAX_DEPTH", "PREDICATES", "REGION_ATOMS", "WORK_LIMIT", "And", "Atom", "Clauses", "Formula",
    "GoalError", "Imply", "Lit", "Not", "NormalFormTooLarge", "Or", "atoms_of", "check_goal",
    "entailed_literals", "evaluate", "expand_regions", "format_goal", "objects_of", "parse_goal",
    "places_of", "read_goal", "safe", "substitute", "to_cnf", "to_dnf", "to_nnf", "visited",
]
