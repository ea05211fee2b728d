"""``nsplan plan``: run a whole planning method (symbolic, auto, cot, fd, mcts) on a problem.

Exit 0 with a validated plan, 1 when no valid plan was found (the summary and the trace
name the failed stage and why), 2 for unusable input. With ``--scene``/``--goal`` or
``--from-json`` the problem is first formulated by the model (``nsplan.formulation.formulate``).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from nsplan.cli.exit_codes import ExitCode
from nsplan.cli.output import ModelProgress, is_terminal
from nsplan.cli.plan_summary import print_summary
from nsplan.errors import ConfigError
from nsplan.model import Plan, Task, format_plan, write_plan
from nsplan.planners import Budget

if TYPE_CHECKING:
    from nsplan.llm import Deadline, LanguageModel, UsageLedger
    from nsplan.pipeline.methods import ResolvedMethod


def register(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    """Add the ``plan`` command."""
    from nsplan.pipeline.methods import METHODS  # the registry names the methods

    p = subparsers.add_parser(
        "plan",
        help="plan with a whole method: decomposition + subgoal planner, CoT, FD, MCTS",
        description=(
            "Plan PROBLEM in DOMAIN with a method and validate the plan. Exit code: 0 a "
            "validated plan, 1 no valid plan (the trace names the failed stage), 2 bad input."
        ),
        epilog=(
            "examples:\n"
            "  nsplan plan domain.pddl p01.pddl --method symbolic --decomposer agenda\n"
            "  nsplan plan domain.pddl p01.pddl --method fd --alias lama-first -o p01.plan\n"
            "  nsplan plan domain.pddl p01.pddl --method symbolic --llm embedded --trace t.json\n"
            "  nsplan plan domain.pddl --scene scene.txt --goal 'stack b1 on b2' --llm SPEC\n"
        ),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("domain", help="domain PDDL file")
    p.add_argument("problem", nargs="?", help="problem PDDL file (or --scene/--goal, --from-json)")
    p.add_argument(
        "--method",
        default="symbolic",
        help=f"one of {', '.join(METHODS)}, "
        "optionally with :key=value parameters (default symbolic)",
    )
    p.add_argument("--decomposer", choices=("llm", "agenda", "landmarks", "none"))
    p.add_argument("--llm", metavar="SPEC", help="language model spec (default: embedded)")
    p.add_argument("--alias", metavar="NAME", help="Fast Downward alias for fd/the subgoal planner")
    p.add_argument(
        "--time-limit",
        type=float,
        default=120.0,
        metavar="S",
        help="seconds for the whole run: formulation, decomposition and planning (default 120)",
    )
    p.add_argument("-o", "--output", metavar="PLANFILE", help="write the validated plan here")
    p.add_argument("--trace", metavar="TRACE.json", help="write the JSON trace here")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--max-depth", type=int, help="re-decomposition depth limit (default 2)")
    p.add_argument("--val", metavar="PATH", help="also require VAL's verdict (a Validate binary)")
    p.add_argument(
        "--code", metavar="ROBOT.py", help="write the validated plan's checked robot program here"
    )
    p.add_argument(
        "--simulate", metavar="DIR", help="execute the validated plan in the simulator into DIR"
    )
    g = p.add_argument_group("MCTS planner")
    g.add_argument("--ns", type=int)
    g.add_argument("--mcts-iterations", type=int)
    g.add_argument("--temperature", type=float)
    g.add_argument(
        "--constrain",
        choices=("grammar", "grammar-first", "applicable", "applicable-to-goal", "none"),
        help="decoding constraint: the plan grammar (default), applicable actions line by line "
        "(one model call per step; -to-goal: no end before the subgoal holds), or none "
        "(the paper's free sampling)",
    )
    g.add_argument("--resample-rounds", type=int)
    g.add_argument("--fallback", choices=("symbolic", "none"))
    g.add_argument("--tree-dir", metavar="DIR")
    f = p.add_argument_group("formulation (instead of PROBLEM)")
    f.add_argument("--scene", metavar="SCENE.txt", help="natural-language scene description")
    f.add_argument("--image", metavar="IMG", help="scene image for a multimodal model")
    f.add_argument("--goal", metavar="TEXT", help="natural-language goal")
    f.add_argument(
        "--from-json", metavar="PROBLEM.json", help="scene and goal of a generated problem"
    )
    p.set_defaults(run=run)


def _flags(args: argparse.Namespace) -> dict[str, Any]:
    """Map the method flags onto the method's parameters (None: not given)."""
    return {
        "decomposer": args.decomposer,
        "alias": args.alias,
        "max_depth": args.max_depth,
        "val": args.val,
        "ns": args.ns,
        "iterations": args.mcts_iterations,
        "temperature": args.temperature,
        "constrain": args.constrain,
        "resample_rounds": args.resample_rounds,
        "fallback": args.fallback,
        "tree_dir": args.tree_dir,
    }


def _check_record_domain(path: str, data: dict[str, Any], domain_text: str) -> None:
    """Refuse a problem record of another domain than DOMAIN (it would go to the model)."""
    from nsplan.pddl import parse_domain

    wanted = data.get("domain")
    name = parse_domain(domain_text).name
    if isinstance(wanted, str) and wanted.lower() != name.lower():
        raise ConfigError(f"{path}: the record is for domain {wanted!r}, but DOMAIN is {name!r}")


def _check_before_work(
    args: argparse.Namespace, method: ResolvedMethod, limit: float | None
) -> None:
    """Refuse, before any model or planner runs, what would only fail after planning: the
    output paths, a negative seed, a missing VAL, a Fast Downward portfolio given less time
    than its time slices need (``nsplan solve`` refuses the same)."""
    from nsplan.cli.output import check_output_dir, check_output_file
    from nsplan.planners import FD_CONFIGS

    for value, option in ((args.output, "-o"), (args.trace, "--trace"), (args.code, "--code")):
        if value:
            check_output_file(value, option)
    if args.simulate:
        check_output_dir(args.simulate, "--simulate")
    if args.seed < 0:
        raise ConfigError(f"--seed must be >= 0, got {args.seed}")
    val = method.params.get("val")
    if val and not Path(val).is_file():
        raise ConfigError(f"--val {val}: no such VAL binary")
    # Fast Downward alone on the whole task gets the whole limit (subgoals get less).
    cfg = FD_CONFIGS.get(str(method.params["alias"])) if method.name == "fd" else None
    if cfg is not None and cfg.portfolio and (limit is None or limit < (cfg.min_time_s or 0)):
        raise ConfigError(
            f"the portfolio {cfg.name} needs a time limit of at least {cfg.min_time_s:g} s "
            f"(its time slices), got {limit}"
        )


def run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Run ``nsplan plan``; SIGTERM and SIGHUP stop it as Ctrl-C does, said in one line, with
    exit code 128 + the signal (the planner's process group is killed on the way out)."""
    from nsplan.cli.signals import until_signal

    return until_signal(lambda: _run(args, out, err), err)


def _run(args: argparse.Namespace, out: TextIO, err: TextIO) -> int:
    """Formulate if asked, plan, validate, print a summary; return the exit code.

    ``--time-limit`` is one deadline for the whole run: formulation (model loading included)
    spends from it, planning gets what is left, and every model call carries it, so that a
    long generation is stopped rather than waited for.
    """
    from nsplan.llm import Deadline, UsageLedger, WatchedModel, default_spec, make_model
    from nsplan.llm.spec import parse_spec
    from nsplan.pipeline.methods import make_method, resolve_method

    limit = Budget(time_s=args.time_limit).time_s  # checked here, before any work
    deadline = Deadline.after(limit) if limit is not None else None
    # Resolved once, before any work: every parameter's name, type and range is checked.
    method = resolve_method(args.method, flags=_flags(args))
    ledger = UsageLedger()
    formulating = args.scene is not None or args.goal is not None or args.from_json is not None
    if formulating and args.problem is not None:
        raise ConfigError("give either PROBLEM or --scene/--goal/--from-json, not both")
    if not formulating and args.problem is None:
        raise ConfigError("give a PROBLEM file, or --scene and --goal, or --from-json")
    _check_before_work(args, method, limit)
    progress = ModelProgress(err) if is_terminal(err) else None
    model = None
    # The model spec with its defaults and the environment applied, once.
    llm_spec = parse_spec(args.llm or default_spec()) if method.uses_model or formulating else None
    if llm_spec is not None:
        raw = make_model(llm_spec)
        model = WatchedModel(raw, deadline=deadline, progress=progress)
    try:
        task, formulation = _task(args, formulating, model, ledger, out, err, deadline, progress)
        if task is None:
            return ExitCode.NEGATIVE
        left = None if deadline is None else deadline.remaining()
        if deadline is not None and left is not None and left <= 0:
            reason = f"time limit of {deadline.limit_s:g} s reached before planning started"
            verdict = {"success": False, "failure_stage": "planning", "failure_reason": reason}
            _write_trace(args.trace, {"formulation": formulation, "verdict": verdict})
            print(f"no valid plan: {reason}", file=out)
            return ExitCode.NEGATIVE
        planner = make_method(method, model=model, seed=args.seed, ledger=ledger)
        print(f"nsplan plan: {planner.name} on {task.name} ...", file=err)
        if progress is not None:
            progress.start("planning")
        try:
            result = planner.solve(task, Budget(time_s=left))
        finally:
            if progress is not None:
                progress.stop()
    finally:
        if model is not None:
            model.close()
    trace = dict(result.details.get("trace") or {"result": result.to_record()})
    if model is not None:  # which weights (and LoRA adapter, by hash) made this plan
        trace["model"] = model.identity.to_record()
    if formulation is not None:
        trace["formulation"] = formulation
    _write_trace(args.trace, trace)
    model_name = str(llm_spec) if llm_spec is not None else None
    print_summary(result, out, method.plans_with_model, model_name)
    if result.plan is not None:
        if args.output:
            write_plan(args.output, result.plan)
        else:
            print(format_plan(result.plan), end="", file=out)
        return _robot_steps(args, task, result.plan, out)
    return ExitCode.NEGATIVE


def _task(
    args: argparse.Namespace,
    formulating: bool,
    model: LanguageModel | None,
    ledger: UsageLedger,
    out: TextIO,
    err: TextIO,
    deadline: Deadline | None,
    progress: ModelProgress | None,
) -> tuple[Task | None, dict[str, Any] | None]:
    """Return the task to plan (read, or formulated by the model) and the formulation record.

    A failed formulation is said in one line and written to the trace; the task is then None.
    """
    if not formulating:
        from nsplan.pddl import load_task

        return load_task(args.domain, args.problem), None
    if model is None:
        raise ConfigError("formulation needs a language model")
    task, formulation, reason = _formulate(args, model, ledger, err, deadline, progress)
    if task is None:
        verdict = {"success": False, "failure_stage": "formulation", "failure_reason": reason}
        _write_trace(args.trace, {"formulation": formulation, "verdict": verdict})
        print(f"formulation failed: {reason}", file=out)
    return task, formulation


def _robot_steps(args: argparse.Namespace, task: Task, plan: Plan, out: TextIO) -> int:
    """Write the robot program and run the simulation of a validated plan, when asked."""
    if args.code:
        from nsplan.robot import translate

        program = translate(task, plan)
        Path(args.code).write_text(program.source, encoding="utf-8")
        print(
            f"robot program: {args.code} ({len(program.calls)} calls, {program.translator})",
            file=out,
        )
    if args.simulate:
        from nsplan.sim import simulate

        outcome = simulate(task, plan, Path(args.simulate))
        verdict = "goal holds" if outcome.goal_holds else "goal NOT reached"
        print(f"simulation: {args.simulate}: {verdict}", file=out)
        if not outcome.goal_holds:
            return ExitCode.NEGATIVE
    return ExitCode.OK


def _formulate(
    args: argparse.Namespace,
    model: Any,
    ledger: Any,
    err: TextIO,
    deadline: Deadline | None,
    progress: ModelProgress | None,
) -> tuple[Task | None, dict[str, Any], str]:
    """Run the formulation stage; return the task (None on failure), its record, and why not."""
    from nsplan.formulation import formulate
    from nsplan.pddl import read_text

    domain_text = read_text(args.domain)
    if args.from_json:
        try:
            data = json.loads(Path(args.from_json).read_text(encoding="utf-8"))
            scene, goal = str(data["scene"]), str(data["goal"])
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise ConfigError(
                f"{args.from_json}: not a problem record with scene and goal: {exc}"
            ) from None
        _check_record_domain(args.from_json, data, domain_text)
    else:
        if args.scene is None or args.goal is None:
            raise ConfigError("formulation needs both --scene and --goal")
        try:
            scene = Path(args.scene).read_text(encoding="utf-8")
        except OSError as exc:
            raise ConfigError(f"cannot read scene {args.scene}: {exc}") from None
        except UnicodeDecodeError:
            raise ConfigError(f"--scene {args.scene}: not UTF-8 text") from None
        goal = args.goal
    if not goal.strip():
        raise ConfigError("formulation needs a goal: the goal text is empty")
    image = None
    if args.image:
        from nsplan.llm import Image

        image = Image.from_path(args.image)
    if progress is None:
        print("nsplan plan: formulating the problem ...", file=err)
    else:
        progress.start("formulating the problem")
    try:
        res = formulate(
            domain_text,
            scene,
            goal,
            model,
            image=image,
            ledger=ledger,
            seed=args.seed,
            deadline=deadline,
            progress=progress,
        )
    finally:
        if progress is not None:
            progress.stop()
    # Out of time, the last error is the reason; earlier rounds' errors would bury it.
    reason = res.errors[-1] if res.time_limit_reached else "; ".join(res.errors[:3])
    return (res.task if res.ok else None), res.to_record(), reason or "no answer"


def _write_trace(path: str | None, trace: dict[str, Any]) -> None:
    if not path:
        return
    target = Path(path)
    tmp = target.with_name(f".{target.name}.tmp")
    tmp.write_text(
        json.dumps(trace, indent=2, sort_keys=True, default=str) + "\n", encoding="utf-8"
    )
    tmp.replace(target)
