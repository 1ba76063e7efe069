"""``python -m sgplan.task.sascmd IN.sas --leave-out '(a x) (b y)' ... --sas-file OUT.sas``
applies ``sgplan.task.sas.leave_out`` to a file: the step that ``-v`` prints, so a user can
re-run a planner call by hand; and the ``--leave-out`` options that stand for skeletons."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence

from sgplan.errors import InputError, PlannerError
from sgplan.task.fd import GroundAction
from sgplan.task.sas import leave_out, parse_sas, write_sas


def parse_steps(text: str) -> tuple[GroundAction, ...]:
    """``(a x y) (b z)`` → ground actions (lower-cased, as FD prints plans)."""
    steps = []
    for part in text.replace(")", ")\n").splitlines():
        part = part.strip()
        if not part:
            continue
        if not (part.startswith("(") and part.endswith(")")) or len(part[1:-1].split()) == 0 or "(" in part[1:]:
            raise InputError(f"--leave-out: expected steps like '(move a b)', got {part[:60]!r}")
        words = part[1:-1].lower().split()
        steps.append(GroundAction(words[0], tuple(words[1:])))
    return tuple(steps)


def leave_out_argv(skeletons: Sequence[Sequence[GroundAction]]) -> list[str]:
    """The ``--leave-out`` options that ``main`` turns back into ``skeletons``' action sets."""
    args: list[str] = []
    for s in skeletons:
        args += ["--leave-out", " ".join(str(a) for a in dict.fromkeys(s))]
    return args


def main(argv: Sequence[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m sgplan.task.sascmd", description="Forbid action sets on a SAS task.")
    ap.add_argument("sas", help="FD translator output (output.sas)")
    ap.add_argument("--leave-out", action="append", default=[], metavar="STEPS",
                    help="the actions of one earlier skeleton, '(a x) (b y)': every plan leaves out one")
    ap.add_argument("--sas-file", required=True, help="where to write the edited task")
    args = ap.parse_args(argv)
    try:
        with open(args.sas) as f:
            task = parse_sas(f.read())
        edited = leave_out(task, [parse_steps(s) for s in args.leave_out]).task
        with open(args.sas_file, "w") as f:
            f.write(write_sas(edited))
    except (InputError, PlannerError, OSError) as exc:
        print(f"sgplan: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
