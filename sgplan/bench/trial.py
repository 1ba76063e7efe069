"""One trial: a solve of one goal on one map with one encoding and one object setting, run in
a fresh process (`execute`) and turned into one results-database row."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

from sgplan.bench.db import trial_key
from sgplan.bench.fresh import OK, Limits, Measured, run_fresh
from sgplan.errors import status_exit_code

@dataclass(frozen=True)
class Trial:
    suite: str
    map: str
    encoding: str  # relaxed, direct or auto
    setting: str
    seed: int
    goal: str
    problem: str  # the map's problem file; start and goal are replaced
    start: tuple[float, float] | None = None
    objects: str = "incremental"  # the solver's object mode
    suspicious: bool = True  # False: the map's suspicious objects are ordinary obstacles
    clauses: int = 0
    literals: int = 0
    time_limit: float = 60.0

    def identity(self) -> dict[str, Any]:
        """What makes two trials the same (the time limit and file locations do not)."""
        d = dataclasses.asdict(self)
        for k in ("problem", "time_limit"):
            d.pop(k)
        d["start"] = list(self.start) if self.start else None
        return d

    @property
    def key(self) -> str:
        return trial_key(self.identity())


def run_trial(trial: Trial) -> dict[str, Any]:
    """The child side: solve and summarise (runs inside the fresh process)."""
    from sgplan.errors import SgplanError
    from sgplan.plan import InspectObject
    from sgplan.problem import load_problem
    from sgplan.solve import SolveOptions, solve
    from sgplan.task import TaskPlanner

    try:
        with TaskPlanner() as planner:
            planner.prestart()  # the planner worker starts while the problem loads
            prob = load_problem(trial.problem)
            robot = prob.robot if trial.start is None else dataclasses.replace(prob.robot, start=(*trial.start, 0.0))
            prob = dataclasses.replace(prob, robot=robot, goal=trial.goal, suspicious=prob.suspicious if trial.suspicious else {})
            planner.warm()  # its start-up is the process's, like the imports: not the solve's time
            res = solve(prob, SolveOptions(encoding=trial.encoding, objects=trial.objects, time_limit=trial.time_limit,
                                           planner_time_limit=trial.time_limit, seed=trial.seed), task_planner=planner,
                        context=_held_context(prob) if trial.setting == "warm" else None)
    except SgplanError as e:
        return {"status": "error", "exit_code": e.exit_code, "message": str(e)}
    plan = res.plan
    return {
        "status": plan.status, "exit_code": status_exit_code(plan.status), "message": plan.message, "stats": dict(plan.stats),
        "plan": plan.to_json(), "inspections": sum(isinstance(m, InspectObject) for m in plan.motion),
        "places": len(prob.scene.places),
    }


def _held_context(prob: Any) -> Any:
    """The SceneContext of a process that holds the scene (a batch, a robot that replans): its
    place index and piece graph built before the goal arrives."""
    from sgplan.motion.context import SceneContext

    ctx = SceneContext(prob.scene, prob.robot)
    _ = ctx.pieces  # builds the index too
    return ctx


def execute(trial: Trial, memory_mb: float | None = 4096.0) -> dict[str, Any]:
    """Run `trial` in a fresh process under its limits; the database row (never raises for the
    trial's own failures: a crash or a time-out is the row's status)."""
    m = run_fresh(run_trial, {"trial": trial}, Limits(time_s=trial.time_limit, memory_mb=memory_mb))
    return to_row(trial, m)


def to_row(trial: Trial, m: Measured) -> dict[str, Any]:
    from sgplan.goals import atoms_of, parse_goal

    out: dict[str, Any] = m.value if m.status == OK else {"status": m.status, "exit_code": m.exit_code, "message": m.error}
    st = out.get("stats", {})
    added = st.get("objects_added")
    return {
        "key": trial.key, "suite": trial.suite, "map": trial.map, "encoding": trial.encoding, "setting": trial.setting,
        "seed": trial.seed, "goal": trial.goal, "status": out["status"], "exit_code": out.get("exit_code"),
        "chosen_encoding": st.get("encoding"), "clauses": trial.clauses, "literals": trial.literals,
        "goal_symbols": len(atoms_of(parse_goal(trial.goal))), "time_limit": trial.time_limit,
        "time_total": st.get("time_total"), "time_compile": st.get("time_compile"), "time_task": st.get("time_task"),
        "time_mid": st.get("time_mid"), "time_low": st.get("time_low"), "time_verify": st.get("time_verify"),
        "wall_s": m.wall_s, "planner_calls": st.get("planner_calls"), "skeletons": st.get("skeletons_tried"),
        "objects_added": len(added) if added is not None else None, "inspections": out.get("inspections"),
        "kept_places": st.get("kept_places"), "path_m": st.get("path_length"), "peak_mb": m.peak_mb if m.peak_mb == m.peak_mb else None,
        "message": out.get("message", ""), "params": trial.identity(),
        "metrics": {k: v for k, v in (("objects_added", added), ("places", out.get("places"))) if v} or None,
        "plan": out.get("plan"),
    }
