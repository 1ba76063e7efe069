"""Compile a problem to PDDL: encodings (direct | relaxed), place pruning, names, symbol maps."""

from sgplan.compile.encode import compile_problem
from sgplan.compile.names import SymbolMap, decode, pddl_name
from sgplan.compile.pddl import ENCODINGS, domain_path, domain_text
from sgplan.compile.task import CompiledTask, Feedback, PoseSymbol

__all__ = [
    "ENCODINGS",
    "CompiledTask",
    "Feedback",
    "PoseSymbol",
    "SymbolMap",
    "compile_problem",
    "decode",
    "domain_path",
    "domain_text",
    "pddl_name",
]
