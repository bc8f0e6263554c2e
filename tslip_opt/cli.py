"""Command-line interface. Exit codes: 0 ok, 1 run failed, 2 bad input, 130 interrupted."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import yaml

from . import __version__
from .errors import SpecError, TslipError
from .statuses import Status

EXIT_OK, EXIT_FAILED, EXIT_BAD_INPUT = 0, 1, 2
MAX_LISTED = 50  # failed sweep cases listed one a line; an atlas has hundreds
EXIT_INTERRUPTED = 130  # the shell's convention for a process ended by SIGINT (128 + 2)


def _cmd_check(args) -> int:
    from .results import initial_guess
    from .spec import load_problem

    problem = load_problem(args.file)
    initial_guess(problem, args.file)  # read as `solve` reads it: a bad file is rejected now
    print(yaml.safe_dump(problem.resolved(), sort_keys=False), end="")
    print(f"# ok: {args.file} is valid (digest {problem.digest()})", file=sys.stderr)
    return EXIT_OK


def _cmd_schema(args) -> int:
    from .spec import Problem

    print(json.dumps(Problem.model_json_schema(by_alias=True), indent=2))
    return EXIT_OK


def _cmd_simulate(args) -> int:
    import numpy as np

    from . import conventions as cv
    from .guess import touchdown_state
    from .model import PARAM_INDEX, parameter_vector
    from .simulate import VPTorque, simulate_step
    from .spec import load_problem

    problem = load_problem(args.file)
    P = parameter_vector(problem)
    X0 = touchdown_state(problem)
    if problem.initial_guess.from_:  # the touch-down state and design of a previous solution
        from .api import initial_iterate
        from .solver import design_params

        start = initial_iterate(problem, args.file)
        X0, P = start.X[0], design_params(problem, start.D)
    step = simulate_step(X0, P, VPTorque(problem.vp.frame, problem.model.damper))
    print(f"status            {step.status} {step.message}".rstrip())
    leg_deg = cv.alpha_to_leg_deg(P[PARAM_INDEX["touchdown_alpha"]])
    print(
        f"touch-down        leg {leg_deg:.2f} deg, "
        f"trunk {cv.pitch_to_trunk_deg(X0[2]):.2f} deg, v = ({X0[3]:.3f}, {X0[4]:.3f}) m/s"
    )
    if step.ok:
        step_time = step.t_touchdown
        print(
            f"take-off          {step.takeoff_condition} at {step.t_takeoff:.4f} s "
            f"(midstance {step.t_midstance:.4f} s)"
        )
        print(f"duty factor       {step.t_takeoff / step_time:.4f}")
        print(
            f"step              {step.step_length:.4f} m in {step_time:.4f} s "
            f"-> {step.step_length / step_time:.4f} m/s"
        )
        nxt = step.next_td_state
        gap = nxt - X0  # the angles in the paper's degrees, as everywhere else
        gap[2] = cv.pitch_to_trunk_deg(nxt[2]) - cv.pitch_to_trunk_deg(X0[2])
        gap[5] = cv.pitch_rate_to_trunk_rate_deg(nxt[5]) - cv.pitch_rate_to_trunk_rate_deg(X0[5])
        print(
            f"next TD - this TD {np.array2string(gap, precision=4)} (x m, y m, trunk angle deg, "
            "vx m/s, vy m/s, trunk rate deg/s)"
        )
    return EXIT_OK if step.ok else EXIT_FAILED


def _gait_lines(d: dict) -> list[str]:
    """The gait of a solution.json dict (or, failed, its closest iterate): speed, step, angles."""
    g, hip = d["gait"], (d.get("work") or {}).get("hip")
    return [
        f"speed             {g['speed']:.4g} m/s, duty factor {g['duty_factor']:.4f}, "
        f"step {g['step_length']:.4f} m in {g['step_time']:.4f} s",
        f"take-off          {d['takeoff_condition']}",
        f"touch-down angle  {d['touchdown']['leg_angle_deg']:.3f} deg, trunk "
        f"{d['touchdown']['trunk_angle_deg']:.3f} deg",
        f"damping           {d['model']['damping']:.2f} "
        f"{'N s/m^2' if d['model']['damper'] == 'bilinear' else 'N s/m'}",
        *_objective_lines(d, hip),
    ]


def _objective_lines(d: dict, hip: dict | None) -> list[str]:
    """The objective's physical value (from the certified step) with its unit, and apart from
    it the NLP's value, which adds smoothing and penalties (older files: the NLP's only)."""
    record, nlp = d.get("objective") or {}, d["solver"]["objective"]
    net = f"; hip net work {hip['net']:.3f} J" if hip else ""
    if record.get("value") is None:
        return [f"objective         {nlp:.6g} (the NLP's value){net}"]
    terms = " + ".join(
        f"{t['weight']:g} x {t['name']} [{t['unit']}]"
        if t["weight"] != 1
        else f"{t['name']} [{t['unit']}]"
        for t in record["terms"]
    )
    return [
        f"objective         {record['value']:.6g} = {terms}{net}",
        f"                  (the NLP's value {nlp:.6g} adds the smoothing of |power| and "
        f"any torque-jump penalty)",
    ]


def _run_lines(d: dict) -> list[str]:
    """How a solution.json dict was found: solver, certificate, stability."""
    from .tables import solver_outcome

    v, s, st = d["verification"], d["solver"], d.get("stability") or {}
    lines = [
        f"solver            {s['iterations']} iterations, {s['solve_time_s']:.3f} s solve, "
        f"{s['build_time_s']:.3f} s build, {solver_outcome(s)}"
        + (" (compiled)" if s.get("compiled") else "")
    ]
    if v:
        lines.append(
            f"certificate       {'passed' if v['passed'] else 'FAILED'}, periodicity "
            f"residual {v['periodicity_residual']:.2e}"
        )
    if "spectral_radius" in st:
        verdict = st.get("verdict") or ("stable" if st["stable"] else "unstable")
        lines.append(
            f"stability         {verdict} (spectral "
            f"radius {st['spectral_radius']:.4g} of the step-to-step return map)"
        )
    if st.get("closed_loop"):
        lines.append(_closed_loop_line(st["closed_loop"]))
    return lines


def _closed_loop_line(closed: dict) -> str:
    """The closed loop of a stability record: verdict, radius, gains."""
    gains = ", ".join(f"{k} {v:.4g}" for k, v in closed["gains"].items())
    return (
        f"closed loop       {closed['verdict']} (spectral radius {closed['spectral_radius']:.4g}; "
        f"{gains})"
    )


def _stabilize_sweep(directory: str) -> int:
    """``stabilize`` of a sweep directory: one gain set for every certified gait (minimax)."""
    from .perturb import stabilize_sweep

    out = stabilize_sweep(directory)
    gains = ", ".join(f"{k} {v:.4g}" for k, v in out["gains"].items())
    print(f"one gain set      {gains}")
    print(
        f"stable            {out['stable_closed_loop']} of {out['certified']} certified gaits "
        f"closed loop ({out['stable_open_loop']} open loop); worst closed-loop spectral radius "
        f"{out['worst_closed_loop_spectral_radius']:.4g}"
    )
    print(f"written           {Path(directory) / 'stabilize.json'}")
    return EXIT_OK if out["stable_closed_loop"] == out["certified"] else EXIT_FAILED


def _cmd_stabilize(args) -> int:
    from .perturb import stabilize
    from .results import is_sweep

    if is_sweep(args.directory):
        return _stabilize_sweep(args.directory)
    result = stabilize(args.directory)
    print(
        f"open loop         {result['open_loop']['verdict']} (spectral radius "
        f"{result['open_loop']['spectral_radius']:.4g})"
    )
    print(_closed_loop_line(result["closed_loop"]))
    print(
        f"written           {Path(args.directory) / 'solution.json'} (problem.control, "
        "stability.closed_loop)"
    )
    return EXIT_OK if result["closed_loop"]["stable"] else EXIT_FAILED


def _add_stabilize_parser(sub) -> None:
    p = sub.add_parser(
        "stabilize",
        help="design touch-down-angle gains that minimise the "
        "closed-loop spectral radius of a certified gait, written into its solution.json",
    )
    p.add_argument(
        "directory",
        help="a solution directory, or a sweep directory: one gain set "
        "for all its certified gaits (minimax), into DIR/stabilize.json",
    )
    p.set_defaults(run=_cmd_stabilize)


def _cmd_perturb(args) -> int:
    from .perturb import perturb

    if args.steps < 1:
        raise SpecError(f"--steps {args.steps}: must be at least 1")
    if args.largest_step:
        return _largest_step(args)
    kind, size = next(
        (k, v)
        for k, v in (
            ("ground_step", args.ground_step),
            ("push", args.push),
            ("trunk_kick", args.trunk_kick),
        )
        if v is not None
    )
    out = perturb(args.directory, kind, size, args.steps)
    for loop in ("open_loop", "closed_loop"):
        run = out[loop]
        if run is None:
            print(f"{loop.replace('_', ' '):<17} none (no gains: run `tslip-opt stabilize`)")
            continue
        last = f"{run['deviation'][-1]:.2e}" if run["deviation"] else "-"
        what = (
            f"fell ({run['fell']})"
            if run["fell"]
            else "recovered"
            if run["recovered"]
            else "settled elsewhere"
            if run["settled"]
            else "not recovered"
        )
        print(
            f"{loop.replace('_', ' '):<17} {what}; deviation after {len(run['deviation'])} "
            f"steps {last}"
        )
    print(f"written           {Path(args.directory) / 'perturb.json'}")
    return EXIT_OK


def _largest_step(args) -> int:
    """``perturb --largest-step``: the largest ground steps survived, into solution.json (of a
    sweep: of every case, and DIR/robustness.json)."""
    from .perturb import robustness, robustness_sweep
    from .results import is_sweep

    if is_sweep(args.directory):
        out = robustness_sweep(args.directory, args.steps)
        print(
            f"written           {Path(args.directory) / 'robustness.json'} "
            f"({len(out['cases'])} certified cases)"
        )
        return EXIT_OK
    out = robustness(args.directory, args.steps)
    for loop in ("open_loop", "closed_loop"):
        if loop in out:
            print(
                f"{loop.replace('_', ' '):<17} survives a step down of "
                f"{out[loop]['step_down_m']:.4f} m, "
                f"up {out[loop]['step_up_m']:.4f} m (scan to {out['scan_max_m']:.2f} m)"
            )
    print(f"written           {Path(args.directory) / 'solution.json'} (stability.robustness)")
    return EXIT_OK


def _add_perturb_parser(sub) -> None:
    p = sub.add_parser(
        "perturb",
        help="simulate a certified gait's recovery from a perturbation, "
        "open and closed loop, into perturb.json",
    )
    p.add_argument("directory", help="a solution directory (--largest-step: or a sweep's)")
    kind = p.add_mutually_exclusive_group(required=True)
    kind.add_argument(
        "--ground-step",
        type=float,
        metavar="DY",
        help="permanent ground height change, m (< 0: a step down)",
    )
    kind.add_argument("--push", type=float, metavar="DVX", help="forward speed change, m/s")
    kind.add_argument(
        "--trunk-kick",
        type=float,
        metavar="DW",
        help="trunk angular velocity change, rad/s (positive pitching forward)",
    )
    kind.add_argument(
        "--largest-step",
        action="store_true",
        help="find the largest ground step down and up survived (scan, then "
        "bisection), open and closed loop, into solution.json stability.robustness",
    )
    p.add_argument("--steps", type=int, default=30, help="steps to simulate (default 30)")
    p.set_defaults(run=_cmd_perturb)


def _summary_lines(d: dict) -> list[str]:
    """Short human summary of a solution.json dict. Without a certified gait it says so first
    and shows the closest iterate indented under a label, so that its numbers are not read as
    a result."""
    if d["status"] == Status.SUCCESS:
        return [f"status            {d['status']}: {d['message']}", *_gait_lines(d), *_run_lines(d)]
    return [
        f"NO GAIT: {d['status']}: {d['message']}",
        *_run_lines(d),
        "closest iterate (not a gait):",
        *[f"  {line}" for line in _gait_lines(d)],
    ]


def _cmd_solve(args) -> int:
    from .api import solve
    from .solution import write_solution
    from .spec import load_problem, output_directory

    problem = load_problem(args.file)
    directory = Path(args.output) if args.output else output_directory(problem, args.file)
    solution = solve(problem, args.file)
    write_solution(directory, solution)
    print("\n".join(_summary_lines(solution.to_dict())))
    print(f"written           {directory}/solution.json")
    return EXIT_OK if solution.success else EXIT_FAILED


def _start_path(settings: dict, args) -> Path | None:
    """The ``solution.json`` to start from: ``--from`` (relative to the working directory),
    else ``continuation.from`` (relative to it or to the problem file), else None."""
    if args.start is not None or settings["from_"] is None:
        return None if args.start is None else Path(args.start)
    name = settings["from_"]
    candidates = [Path(name), Path(args.file).parent / name]
    found = next((c for c in candidates if c.exists()), None)
    if found is None:
        raise SpecError(
            f"{args.file}: `continuation.from` = {name!r}: no such file (looked for "
            f"{' or '.join(map(str, candidates))})"
        )
    return found


def _branch_progress(key: str, total: int, quiet: bool):
    """A tqdm bar over the points of a branch (on a terminal's stderr), a line for each special
    point and failure; returns (the callback for ``continue_branch``, the bar)."""
    from tqdm import tqdm

    tqdm.monitor_interval = 0  # no monitor thread: the walk forks its workers (``workers``)
    bar = tqdm(
        total=total,
        desc=f"continue {key}",
        unit="point",
        file=sys.stderr,
        disable=True if quiet else None,
    )  # None: no bar when stderr is not a terminal

    def progress(point):
        """Advance the bar; a line for a special point or a point that is not certified."""
        bar.update(1)
        bar.set_postfix_str(f"{key} = {point.parameter:.6g}")
        if point.special or not point.solution.success:
            what = point.special or f"{point.solution.status}: {point.solution.message}"
            bar.write(f"{key} = {point.parameter:.8g}  {what}", file=sys.stderr)

    return progress, bar


def _fold_range(args) -> tuple[float, float, float]:
    """(from, to, step) of ``--fold-in``'s values: numbers, a one-line error otherwise."""
    try:
        first, last = float(args.start), float(args.to)
    except (TypeError, ValueError):
        raise SpecError(
            f"--fold-in {args.fold_in} needs --from VALUE --to VALUE (numbers), got "
            f"--from {args.start!r} --to {args.to!r}"
        ) from None
    step = args.fold_step if args.fold_step is not None else abs(last - first) / 6
    if not step > 0:
        raise SpecError(f"--fold-step = {step!r}: must be positive")
    return first, last, step


def _cmd_fold_curve(args, problem, settings: dict, jobs: int) -> int:
    """Trace the folds of the family in ``--parameter`` along ``--fold-in`` and write them."""
    from .branch_files import write_folds
    from .fold_curve import fold_curve, fold_values
    from .spec import output_directory

    key = settings["parameter"]
    first, last, step = _fold_range(args)
    directory = (
        Path(args.output)
        if args.output
        else output_directory(problem, args.file).with_name(
            f"{Path(args.file).stem}_folds_{key}_in_{args.fold_in}"
        )
    )

    def progress(fold):
        """One line per value of the second parameter."""
        where = (
            f"fold at {key} = {fold.point.parameter:.8g}"
            if fold.point is not None
            else f"no fold: {fold.failure}"
        )
        print(f"{args.fold_in} = {fold.value:.6g}  {where}", file=sys.stderr)

    values = fold_values(first, last, step)
    folds = fold_curve(
        problem,
        key,
        args.fold_in,
        values,
        step=settings["step"],
        max_points=settings["max_points"],
        progress=None if args.quiet else progress,
        jobs=jobs,
    )
    write_folds(directory, folds, problem, key, args.fold_in)
    found = sum(f.point is not None for f in folds)
    print(f"{found} folds of {len(values)} values; written {directory}/folds.json")
    return EXIT_OK if found == len(values) else EXIT_FAILED


def _jobs_option(jobs: int | None) -> int | None:
    """A command's ``--jobs`` (None when not given); a ``SpecError`` naming it below 1."""
    if jobs is not None and jobs < 1:
        raise SpecError(f"`--jobs` = {jobs}: must be at least 1")
    return jobs


def _cmd_continue(args) -> int:
    """Continue a gait in one parameter, or resume the branch already in the directory."""
    from .branch_files import read_branch, write_branch
    from .branch_resume import resume_branch, unswitched
    from .continuation import DIRECTION_SETS, continue_branch, plan, point_jobs, start_gait
    from .spec import load_problem, output_directory
    from .workers import WorkerLost

    problem = load_problem(args.file)
    fold_mode = args.fold_in is not None  # --from and --to are then the values of --fold-in
    settings = plan(
        problem,
        parameter=args.parameter,
        to=None if fold_mode else args.to,
        step=args.step,
        max_points=args.max_points,
        directions=args.directions,
        switch_branches=args.switch_branches or None,
    )
    key = settings["parameter"]  # checked by ``plan``: a bad key is bad input before any solve
    jobs = point_jobs(_jobs_option(args.jobs))  # a bad --jobs is bad input before any solve
    if fold_mode:
        return _cmd_fold_curve(args, problem, settings, jobs)
    start_file = _start_path(settings, args)
    directory = (
        Path(args.output)
        if args.output
        else output_directory(problem, args.file).with_name(
            f"{Path(args.file).stem}_continue_{key}"
        )
    )
    saved = read_branch(directory, problem, key) if (directory / "branch.json").exists() else None
    switching = settings["switch_branches"]
    if saved is not None and not saved.resumable and not (switching and unswitched(saved)):
        print(f"nothing to resume in {directory}: every direction has ended")
    start = start_gait(problem, start_file) if start_file is not None and not saved else None
    walked = len(DIRECTION_SETS[settings["directions"]]) if settings["to"] is None else 1
    progress, bar = _branch_progress(key, settings["max_points"] * walked, args.quiet)
    options = {
        "to": settings["to"],
        "step": settings["step"],
        "max_points": settings["max_points"],
        "progress": progress,
        "jobs": jobs,
    }
    with bar:
        if saved is not None:
            try:
                data = resume_branch(saved, problem, key, switching, **options).data
            except WorkerLost:  # in a switch walked on resume: what was saved stays resumable
                return _worker_lost()
        else:
            branch = continue_branch(
                problem,
                key,
                directions=settings["directions"],
                start=start,
                switch_branches=settings["switch_branches"],
                **options,
            )
            write_branch(directory, branch, problem)
            data = read_branch(directory, problem, key).data
    return _branch_outcome(data, directory, key)


def _branch_outcome(data: dict, directory: Path, key: str) -> int:
    """Print how a written branch (``branch.json``'s ``data``) ended; the exit code."""
    from .continuation import INTERRUPTED, WORKER_LOST

    for direction, why in data["ends"].items():
        print(f"{direction:<5} ended: {why}")
    for b in data.get("branches", []):
        print(
            f"branch {b['branch']} (period {b['period']}, switched onto at {key} = "
            f"{b['switched_at']:.8g}, {b['points']} points) ended: {b['end']}"
        )
    for s in data["special_points"]:
        print(f"{s['type']:<12} at {key} = {s['parameter']:.8g} (point {s['index']})")
    print(f"written           {directory}/branch.json ({len(data['points'])} points)")
    if INTERRUPTED in data["ends"].values():
        print("tslip-opt: interrupted (the points computed are written)", file=sys.stderr)
        return EXIT_INTERRUPTED
    if WORKER_LOST in data["ends"].values():
        return _worker_lost()
    return EXIT_OK


def _worker_lost() -> int:
    """Say that a worker computing a branch's points died (the run is resumable); exit 1."""
    from .continuation import WORKER_LOST

    print(f"tslip-opt: {WORKER_LOST} (the points computed are written)", file=sys.stderr)
    return EXIT_FAILED


def _refuse_sweep_directory(directory: str) -> None:
    """``show`` of a sweep's directory: say what to run instead of "cannot read solution file"."""
    folder = Path(directory)
    if (folder / "summary.json").is_file() or (folder / "cases").is_dir():
        raise SpecError(
            f"{directory}: this is a sweep directory (it has summary.json or cases/), "
            f"not a solution: run `tslip-opt report {directory}` or `tslip-opt compare "
            f"{directory} --objective NAME`, or show one case: `tslip-opt show "
            f"{folder / 'cases' / '<case-id>'}`"
        )


def _cmd_show(args) -> int:
    from .results import load
    from .tables import solution_tables

    _refuse_sweep_directory(args.directory)
    saved = load(args.directory)
    if args.json:
        keys = (
            "status",
            "message",
            "takeoff_condition",
            "gait",
            "work",
            "energy",
            "cost_of_transport",
            "metrics",
            "objectives",
            "stability",
            "model",
            "vp",
            "touchdown",
        )
        print(json.dumps({k: saved.data.get(k) for k in keys}, indent=2))
        return EXIT_OK
    print("\n".join(_summary_lines(saved.data)))
    print()
    print(solution_tables(saved.data) or "(no analysis: the gait was not re-simulated)")
    return EXIT_OK


def _cmd_sweep(args) -> int:
    import os

    from .codegen import mode, prepare_sweep, private_cache_dir
    from .results import read_sweep_rows
    from .sweep_run import run_sweep
    from .sweep_spec import load_sweep

    if mode() != "never":  # an unsafe cache is bad input now, not an error in every case
        private_cache_dir()

    sweep = load_sweep(args.file)
    directory = Path(args.output) if args.output else sweep.output_directory()
    jobs = _jobs_option(args.jobs) or os.cpu_count() or 1
    prepare_sweep(args.file)  # its missing libraries, compiled together
    run_sweep(
        sweep,
        directory,
        jobs=jobs,
        dask=args.dask,
        progress=not args.quiet,
        retry_failed=args.retry_failed,
        log=print,
    )
    rows = read_sweep_rows(directory)  # summary.json, or the table (output.table)
    ok = sum(r["status"] == Status.SUCCESS for r in rows)
    where = (
        f"table {directory}/table.npz"
        if sweep.spec.output.table
        else f"summary in {directory}/summary.csv"
    )
    print(f"{ok} of {len(rows)} cases certified{sweep.auto_skips_note()}; {where}")
    failed = [r for r in rows if r["status"] != Status.SUCCESS]
    for r in failed[:MAX_LISTED]:
        print(f"  {r['case_id']}: {r['status']}: {r.get('message') or ''}")
    if len(failed) > MAX_LISTED:
        print(f"  ... and {len(failed) - MAX_LISTED} more without a gait (see the table)")
    return EXIT_OK if ok == len(rows) else EXIT_FAILED


def _cmd_compare(args) -> int:
    from .ranking import compare, format_comparison, write_comparison

    table = compare(args.paths, args.objective, args.by, maximize=args.maximize)
    print(format_comparison(table, args.objective, args.by))
    target = Path(args.output) if args.output else None
    if target is None:
        first = Path(args.paths[0])
        target = (first if first.is_dir() else first.parent) / f"compare_{args.objective}.csv"
    write_comparison(target, table)
    print(f"written {target}")
    return EXIT_OK


def _cmd_report(args) -> int:
    from .report import report_solution, report_sweep
    from .results import is_sweep

    if is_sweep(args.directory):
        manifest = report_sweep(
            args.directory,
            args.output,
            args.objective,
            progress=not args.quiet,
            fold_curves=args.fold_curve,
        )
    elif args.fold_curve:
        raise SpecError(f"--fold-curve: {args.directory} is not a sweep directory")
    else:
        manifest = report_solution(args.directory, args.output)
    print(
        f"report: {manifest['html']} ({len(manifest['figures'])} figures; Markdown twin "
        f"{manifest['markdown']})"
    )
    return EXIT_OK


def _cmd_export(args) -> int:
    from .export import export

    for path in export(args.directory, args.format, args.output):
        print(f"written {path}")
    return EXIT_OK


def _cmd_cache(args) -> int:
    from . import codegen

    if args.action == "build":
        keys = codegen.file_keys(args.file)
        failed = codegen.build(keys, log=lambda line: print(line, flush=True))
        print(
            f"{len(keys) - failed} of {len(keys)} libraries of {args.file} ready in "
            f"{codegen.cache_dir()}"
        )
        return EXIT_FAILED if failed else EXIT_OK
    if args.action == "clear":
        removed, kept = codegen.clear()
        for path, size in removed:
            print(f"removed {path} ({codegen.size_text(size)})")
        print(
            f"{len(removed)} files removed from {codegen.cache_dir()}"
            + (f"; kept those of the compile under way ({kept})" if kept else "")
        )
        return EXIT_OK
    print("\n".join(codegen.listing()))
    return EXIT_OK


def _add_continue_parser(subparsers) -> None:
    """``tslip-opt continue``: its flags are those of the problem's ``continuation:`` section
    (a flag given overrides the key)."""
    p = subparsers.add_parser(
        "continue",
        help="continue a certified gait in one parameter "
        "(pseudo-arclength; folds located) and write the branch",
    )
    p.add_argument("file")
    p.add_argument(
        "--parameter",
        help="the problem key to continue in, e.g. "
        "gait.touchdown_angle_deg (default: continuation.parameter)",
    )
    p.add_argument(
        "--to",
        type=float,
        help="continue towards this value only, ending there (with --fold-in: its last value)",
    )
    p.add_argument("--step", type=float, help="first step, in the parameter's units")
    p.add_argument("--max-points", type=int, help="points per direction (default 50)")
    p.add_argument(
        "--directions",
        choices=("both", "up", "down"),
        help="which way to walk (default both; with --to only towards it)",
    )
    p.add_argument(
        "--from",
        dest="start",
        metavar="SOLUTION_JSON",
        help="start from this solution (re-solved and certified at the problem) "
        "instead of solving the problem; with --fold-in: its first value",
    )
    p.add_argument(
        "--fold-in",
        metavar="KEY",
        help="trace the curve of folds in --parameter "
        "as KEY goes from --from to --to (two-parameter fold continuation)",
    )
    p.add_argument(
        "--fold-step", type=float, help="step of --fold-in's values (default: a sixth of the range)"
    )
    p.add_argument(
        "--switch-branches",
        action="store_true",
        help="at a branch point and a period doubling, walk the branches leaving it too "
        "(the period-2 gaits at a period doubling)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--jobs",
        type=int,
        help="processes computing the points' certified gaits beside the corrector "
        "(default: the usable cores; 1: one after the other in this process)",
    )
    p.add_argument(
        "-o",
        "--output",
        help="output directory (default: "
        "results/<file stem>_continue_<parameter>); a branch already there is "
        "resumed where it was interrupted or ran out of points",
    )
    p.set_defaults(run=_cmd_continue)


def _add_check_parser(subparsers) -> None:
    p = subparsers.add_parser("check", help="validate a problem file and print it fully resolved")
    p.add_argument("file")
    p.set_defaults(run=_cmd_check)


def _add_schema_parser(subparsers) -> None:
    p = subparsers.add_parser("schema", help="print the JSON Schema of problem files")
    p.set_defaults(run=_cmd_schema)


def _add_solve_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "solve", help="find the periodic gait, certify it and write the results"
    )
    p.add_argument("file")
    p.add_argument("-o", "--output", help="output directory (default: results/<file stem>)")
    p.set_defaults(run=_cmd_solve)


def _add_sweep_parser(subparsers) -> None:
    p = subparsers.add_parser("sweep", help="solve every case of a sweep file with continuation")
    p.add_argument("file")
    p.add_argument("-o", "--output", help="output directory (default: the file's output.directory)")
    p.add_argument(
        "--jobs", type=int, default=None, help="local worker processes (default: all cores)"
    )
    p.add_argument(
        "--dask", help="Dask scheduler address, or local:N for a local cluster of N workers"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument(
        "--retry-failed",
        action="store_true",
        help="solve again the cases that failed in an earlier run of this version (kept otherwise)",
    )
    p.set_defaults(run=_cmd_sweep)


def _add_compare_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "compare", help="rank the certified designs of sweeps or solutions by an objective"
    )
    p.add_argument("paths", nargs="+", help="sweep directories and/or solution directories")
    p.add_argument(
        "--objective",
        required=True,
        help="a registered objective (e.g. positive_hip_work) or any summary column",
    )
    p.add_argument("--by", default=None, help="group by this column (e.g. gait.speed)")
    p.add_argument("--maximize", action="store_true", help="larger is better")
    p.add_argument(
        "-o", "--output", help="CSV file to write (default: DIR/compare_<objective>.csv)"
    )
    p.set_defaults(run=_cmd_compare)


def _add_report_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "report", help="HTML + Markdown report with figures of a solution or a sweep"
    )
    p.add_argument("directory", help="a solution directory or a sweep directory")
    p.add_argument("-o", "--output", help="HTML file to write (default: DIR/report/report.html)")
    p.add_argument("--objective", default="positive_hip_work", help="sweeps: rank designs by this")
    p.add_argument(
        "--fold-curve",
        action="append",
        default=[],
        metavar="DIR",
        help="sweeps: draw this curve of folds (continue --fold-in) over the grid (repeatable; "
        "those inside the sweep directory are drawn anyway)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=_cmd_report)


def _add_export_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "export", help="write a solution's or a sweep's results as CSV, .mat, .npz"
    )
    p.add_argument("directory", help="a solution directory or a sweep directory")
    p.add_argument("--format", required=True, choices=("csv", "mat", "npz"))
    p.add_argument(
        "-o",
        "--output",
        help="file to write (a sweep's CSV: a directory; default: "
        "DIR/export/trajectory.FORMAT, sweep.FORMAT or csv/)",
    )
    p.set_defaults(run=_cmd_export)


def _add_show_parser(subparsers) -> None:
    p = subparsers.add_parser("show", help="print the work, energy and gait tables of a solution")
    p.add_argument("directory", help="result directory (or its solution.json)")
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(run=_cmd_show)


def _add_simulate_parser(subparsers) -> None:
    p = subparsers.add_parser("simulate", help="simulate one step from the problem's initial guess")
    p.add_argument("file")
    p.set_defaults(run=_cmd_simulate)


def _add_cache_parser(subparsers) -> None:
    p = subparsers.add_parser(
        "cache", help="list (default), build or clear the compiled NLP libraries"
    )
    actions = p.add_subparsers(dest="action")
    actions.add_parser("list", help="the cached libraries, the compile under way, failed compiles")
    actions.add_parser(
        "build", help="compile every library a problem or sweep file needs, and wait"
    ).add_argument("file")
    actions.add_parser("clear", help="remove the libraries and compile leftovers")
    p.set_defaults(run=_cmd_cache)


def build_parser() -> argparse.ArgumentParser:
    """The command line: the global options and one subcommand per ``_add_<command>_parser``
    (in the order of ``tslip-opt --help``)."""
    parser = argparse.ArgumentParser(
        prog="tslip-opt",
        description="Periodic running gaits of the trunk-SLIP model by "
        "trajectory optimisation, certified by re-simulation. Exit codes: 0 ok, 1 run failed, "
        "2 bad input, 130 interrupted.",
    )
    parser.add_argument(
        "--traceback", action="store_true", help="show tracebacks of internal errors"
    )
    parser.add_argument("--version", action="version", version=f"tslip-opt {__version__}")
    subparsers = parser.add_subparsers(dest="command", required=True)
    _add_check_parser(subparsers)
    _add_schema_parser(subparsers)
    _add_solve_parser(subparsers)
    _add_continue_parser(subparsers)
    _add_sweep_parser(subparsers)
    _add_compare_parser(subparsers)
    _add_report_parser(subparsers)
    _add_export_parser(subparsers)
    _add_show_parser(subparsers)
    _add_simulate_parser(subparsers)
    _add_cache_parser(subparsers)
    _add_stabilize_parser(subparsers)
    _add_perturb_parser(subparsers)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Run the CLI; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        from .codegen import mode

        mode()  # a bad TSLIP_OPT_COMPILE is bad input before any work starts
        return args.run(args)
    except SpecError as exc:
        print(f"tslip-opt: error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except TslipError as exc:
        print(f"tslip-opt: error: {exc}", file=sys.stderr)
        return exc.exit_code
    except BrokenPipeError:  # output piped into `head` and closed: not an error of ours
        sys.stderr.close()
        return EXIT_OK
    except KeyboardInterrupt:
        print("tslip-opt: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except Exception as exc:  # noqa: BLE001 - the CLI shows one line, --traceback shows all
        if args.traceback:
            raise
        print(
            f"tslip-opt: internal error: {type(exc).__name__}: {exc} (rerun with --traceback)",
            file=sys.stderr,
        )
        return EXIT_FAILED
