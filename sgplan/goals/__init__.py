"""Goal formulas: syntax (AST, printer, queries), the parser, logic (normal forms, substitution,
entailed literals) and scene (quantifiers over labels, id checks, region expansion). The names below are the package's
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
    visit_places,
)
from sgplan.goals.scene import (
    MAX_EXPANSION,
    check_goal,
    expand_quantifiers,
    expand_regions,
    ground_goal,
    read_goal,
)
from sgplan.goals.parse import parse_goal
from sgplan.goals.syntax import (
    KINDS,
    MAX_DEPTH,
    OBJECT_AT_PLACE,
    OBJECT_IN_REGION,
    PREDICATES,
    REGION_ATOMS,
    REPORTED,
    SAFE,
    VISITED_PLACE,
    VISITED_REGION,
    And,
    Atom,
    Exists,
    Forall,
    Formula,
    Imply,
    Not,
    Or,
    Term,
    Var,
    atoms_of,
    evaluate,
    format_goal,
    goal_puts,
    object_at,
    objects_of,
    places_of,
    reported,
    safe,
    visited,
)

__all__ = [
    "KINDS", "MAX_DEPTH", "MAX_EXPANSION", "OBJECT_AT_PLACE", "OBJECT_IN_REGION", "PREDICATES", "REGION_ATOMS",
    "REPORTED", "SAFE", "VISITED_PLACE", "VISITED_REGION", "WORK_LIMIT", "And", "Atom",
    "Clauses", "Exists", "Forall", "Formula", "GoalError", "Imply", "Lit", "Not", "NormalFormTooLarge",
    "Or", "Term", "Var", "atoms_of", "check_goal", "entailed_literals", "evaluate", "expand_quantifiers",
    "expand_regions", "format_goal", "goal_puts", "ground_goal", "object_at", "objects_of", "parse_goal",
    "places_of", "read_goal", "reported", "safe", "substitute", "to_cnf", "to_dnf", "to_nnf", "visit_places",
    "visited",
]
