"""Command line: ``safe-curricula train | grid | sweep | report | diagnose | compact | verify | list``.

Every user mistake (unknown name, bad value, malformed YAML, missing or corrupt checkpoint) and
every fault the user must act on (a run another process is writing, a full disk, a NaN in
training) is printed as one line naming the problem, with exit status 2; nothing finished is
overwritten.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from pathlib import Path
from typing import Callable

from safe_curricula.errors import RunWarning, StorageError, UserError

EXIT_USER_ERROR = 2
#: the name column of ``list`` where names run long (``currot4cost_guarded@0``)
WIDE = 22


def _train(args: argparse.Namespace) -> int:
    from safe_curricula.experiment.config import load_yaml, parse_overrides, resolve_config
    from safe_curricula.experiment.train import train

    base = load_yaml(args.config, "config file") if args.config else {}
    flags = {key: value for key, value in (
        ("env", args.env), ("curriculum", args.curriculum), ("learner", args.learner),
        ("seed", args.seed), ("total_steps", args.total_steps), ("num_envs", args.num_envs),
    ) if value is not None}
    overrides = {**parse_overrides(args.overrides), **flags}
    if args.tensorboard:
        overrides["tensorboard"] = True
    cfg = resolve_config(base, overrides)
    run_dir, summary = train(cfg, Path(args.out), resume=args.resume, progress=not args.quiet)
    print(f"run directory: {run_dir}")
    print(json.dumps({k: summary[k] for k in ("final_success", "final_return", "final_cost", "cv_regret", "wall_time_s")}, indent=2))
    return 0


def _grid(args: argparse.Namespace) -> int:
    from safe_curricula.experiment.config import parse_overrides
    from safe_curricula.experiment.grid import run_grid
    from safe_curricula.experiment.studies import load_study

    seeds = _seed_list(args.seeds) if args.seeds else None
    curricula = [name.strip() for name in args.curricula.split(",") if name.strip()] if args.curricula else None
    study = load_study(args.study, parse_overrides(args.overrides), seeds, curricula)
    out = Path(args.out or f"runs/{study.name}")
    also_in = tuple(Path(d) for d in args.also_in)
    for directory in also_in:
        if not directory.is_dir():
            raise UserError(f"--also-in: '{directory}' is not a directory")
    if args.status or args.restart_lost:
        from safe_curricula.experiment.grid_status import delete_lost_runs, format_status, grid_status

        statuses = grid_status(list(study.runs), out, also_in)
        if args.status:
            print(f"study {study.name}: {len(study.runs)} runs in {out}")
            print(format_status(statuses))
            return 0
        for name in delete_lost_runs(statuses, out):
            print(f"deleted {out / name}: it stopped without its checkpoint; it trains again from the start")
    print(f"study {study.name}: {len(study.runs)} runs -> {out} ({args.backend} backend)")
    state = run_grid(list(study.runs), out, backend=args.backend, workers=args.workers, max_retries=args.max_retries,
                     address=args.address, progress=not args.quiet, also_in=also_in)
    for warning in state.warnings:
        print(f"safe-curricula: warning: {warning}", file=sys.stderr)
    failed = {name: state.errors.get(name, "") for name, status in state.status.items() if status == "failed"}
    elsewhere = {name: state.elsewhere[name] for name, status in state.status.items() if status == "elsewhere"}
    by_others = f" ({len(state.finished_elsewhere)} by another driver)" if state.finished_elsewhere else ""
    print(f"complete: {state.count('complete')}/{len(state.jobs)}{by_others}, failed: {len(failed)}, running elsewhere: "
          f"{len(elsewhere)} (details in {out}/grid.json)")
    for name, error in failed.items():
        print(f"  failed {name}: {error}")
    for name, holder in elsewhere.items():
        print(f"  running elsewhere {name}: {holder}")
    return 1 if failed else 0


def _sweep(args: argparse.Namespace) -> int:
    from safe_curricula.experiment.sweep import FILENAME, sweep_runs

    written, problems = sweep_runs(Path(args.runs_dir), force=args.force, progress=not args.quiet,
                                   skip_bad=args.skip_bad_runs)
    for problem in problems:
        print(f"safe-curricula: warning: {problem}", file=sys.stderr)
    print(f"wrote {FILENAME} for {len(written)} runs under {args.runs_dir}")
    return 1 if problems else 0


def _seed_list(text: str) -> list[int]:
    """The value of ``--seeds`` (grid and report) as integers."""
    try:
        return [int(item) for item in text.split(",")]
    except ValueError:
        raise UserError(f"--seeds takes comma-separated integers, got '{text}'") from None


def _selection_flags(parser: argparse.ArgumentParser,
                     seeds_help: str = "comma-separated seeds to report (default: every seed found)") -> None:
    """The run selection that report and tables share."""
    parser.add_argument("--seeds", help=seeds_help)
    parser.add_argument("--study", help="only the runs of this study (name or .yaml) that grid --status counts, "
                                        "labelled as the study's runs (a run of equal settings under another name too)")
    parser.add_argument("--also-in", action="append", default=[], dest="also_in", metavar="DIR",
                        help="also the runs of this folder (repeatable; with --study, where some of its runs sit)")
    parser.add_argument("--learner-revision", type=int, dest="learner_revision",
                        help="only the runs of this learner revision (a folder re-run under a new learner holds both)")
    parser.add_argument("--methods", help="comma-separated method labels, as the report labels them "
                                          "(default: every method found)")
    parser.add_argument("--merge", action="append", default=[], metavar="A=B",
                        help="count the runs labelled A as method B, e.g. a preset that reproduces B under "
                             "another name (repeatable; applied before --methods)")


def _analysis_import_error(exc: ModuleNotFoundError) -> UserError:
    return UserError(f"this command needs the analysis extra ({exc.name} is missing): "
                     "pip install 'safe-curricula[analysis]'")


def _tables(args: argparse.Namespace) -> int:
    try:
        from safe_curricula.analysis.tables import study_tables
    except ModuleNotFoundError as exc:
        raise _analysis_import_error(exc) from None
    notes: list[str] = []
    table = _selected_table(args, notes)
    if not table:
        raise UserError(f"no finished run to tabulate under '{args.runs_dir}'")
    for note in notes:
        print(f"safe-curricula: note: {note}", file=sys.stderr)
    print(study_tables(table, _seed_list(args.seeds) if args.seeds else None), end="")
    return 0


def _headline(args: argparse.Namespace) -> int:
    try:
        from safe_curricula.analysis.headline import draw, headline_tables, headline_text, parse_studies
    except ModuleNotFoundError as exc:
        raise _analysis_import_error(exc) from None
    notes: list[str] = []
    tables = headline_tables(parse_studies(args.studies), [Path(d) for d in args.also_in], notes)
    return _print_tables(headline_text(tables), notes, lambda path: draw(tables, path), args.figure)


def _scaling(args: argparse.Namespace) -> int:
    try:
        from safe_curricula.analysis.scaling import draw, scaling_table, scaling_text
    except ModuleNotFoundError as exc:
        raise _analysis_import_error(exc) from None
    notes: list[str] = []
    table = scaling_table(args.study, Path(args.runs_dir), [Path(d) for d in args.also_in], notes)
    return _print_tables(scaling_text(table), notes, lambda path: draw(table, path), args.figure)


def _study_tables_flags(parser: argparse.ArgumentParser, also_in_help: str) -> None:
    """``--also-in`` and ``--figure`` of the commands that tabulate studies' runs (:func:`_print_tables`)."""
    parser.add_argument("--also-in", action="append", default=[], dest="also_in", metavar="DIR", help=also_in_help)
    parser.add_argument("--figure", help="where to draw the figure (PNG); none by default")


def _print_tables(text: str, notes: list[str], draw: Callable[[Path], None], figure: str | None) -> int:
    """The notes on runs left out (stderr), the markdown tables (stdout), and the figure if asked for."""
    for note in notes:
        print(f"safe-curricula: note: {note}", file=sys.stderr)
    print(text, end="")
    if figure:
        draw(Path(figure))
    return 0


def _regret_by_goal(args: argparse.Namespace) -> int:
    try:
        from safe_curricula.analysis.conflict import regret_by_goal
    except ModuleNotFoundError as exc:
        raise _analysis_import_error(exc) from None
    table = _selected_table(args)
    print(regret_by_goal(table, _seed_list(args.seeds) if args.seeds else None), end="")
    return 0


def _compare(args: argparse.Namespace) -> int:
    try:
        from safe_curricula.analysis.conflict import conflict_comparison, study_name
        from safe_curricula.analysis.methods import parse_merges
        from safe_curricula.analysis.tables import by_method
    except ModuleNotFoundError as exc:
        raise _analysis_import_error(exc) from None
    labels = _method_list(args.methods) or []
    if len(labels) != 2:  # before reading any run: the labels are checked against what is found
        raise UserError(f"--methods: give exactly two labels, got {len(labels)}")
    also_in = [Path(folder) for folder in args.also_in]
    studies = []
    for item in args.studies:  # RUNS_DIR, or STUDY=RUNS_DIR: exactly that study's runs, as grid --status counts them
        study, sep, root = item.partition("=")
        if not sep or Path(item).is_dir():  # a folder whose name holds '=' is a RUNS_DIR
            study, root = None, item
        table = by_method(Path(root), labels, parse_merges(args.merge), args.learner_revision, study,
                          also_in if study else [])
        studies.append((study_name(Path(root)), table))
    print(conflict_comparison(studies, labels, _seed_list(args.seeds) if args.seeds else None), end="")
    return 0


def _conditions(args: argparse.Namespace) -> int:
    try:
        from safe_curricula.analysis.conditions import figure, finished_runs, tables
    except ModuleNotFoundError as exc:
        raise _analysis_import_error(exc) from None
    roots = [Path(root) for root in args.roots]
    for root in roots:
        if not root.is_dir():
            raise UserError(f"runs directory '{root}' does not exist or is not a directory")
    runs = finished_runs(roots, args.env, args.curriculum)
    if not runs:
        raise UserError(f"no finished {args.env} / {args.curriculum} run under {', '.join(map(str, roots))}")
    print(tables(runs))
    if args.figure:
        figure(runs, Path(args.figure))
        print(f"\nlearning curves: {args.figure}")
    return 0


def _selected_table(args: argparse.Namespace, notes: list[str] | None = None) -> dict:
    """The runs of RUNS_DIR chosen by the selection flags (:func:`_selection_flags`), by method and seed."""
    from safe_curricula.analysis.methods import parse_merges
    from safe_curricula.analysis.tables import by_method

    return by_method(Path(args.runs_dir), _method_list(args.methods), parse_merges(args.merge), args.learner_revision,
                     args.study, [Path(d) for d in args.also_in], notes)


def _method_list(text: str | None) -> list[str] | None:
    return [label.strip() for label in text.split(",") if label.strip()] if text else None


def _report(args: argparse.Namespace) -> int:
    try:
        from safe_curricula.analysis.methods import parse_merges
        from safe_curricula.analysis.report import build_report
    except ModuleNotFoundError as exc:
        raise _analysis_import_error(exc) from None

    out = Path(args.out) if args.out else Path(args.runs_dir) / "report"
    seeds = _seed_list(args.seeds) if args.seeds else None
    methods = _method_list(args.methods)
    also_in = [Path(d) for d in args.also_in]
    study = None
    if args.study:
        from safe_curricula.analysis.study import study_runs

        study = study_runs(args.study, Path(args.runs_dir), also_in)
    report = build_report(Path(args.runs_dir), out, band=args.band, reps=args.reps, seeds=seeds,
                          skip_bad=args.skip_bad_runs, methods=methods, merge=parse_merges(args.merge), study=study,
                          also_in=also_in, learner_revision=args.learner_revision, link_figures=args.link_figures)
    for warning in report.warnings:
        print(f"safe-curricula: warning: {warning}", file=sys.stderr)
    print(f"report of {report.num_runs} runs: {report.html} (figures and {report.markdown.name} beside it)")
    return 0


def _diagnose(args: argparse.Namespace) -> int:
    from safe_curricula.analysis.diagnose import diagnose, format_table, parse_fields, stopped_line
    from safe_curricula.analysis.load import load_runs

    fields = parse_fields(args.fields)
    diagnoses = []
    for root in args.runs:
        loaded = load_runs(Path(root), skip_bad=args.skip_bad_runs)
        for problem in loaded.skipped:
            print(f"safe-curricula: warning: {problem}", file=sys.stderr)
        diagnoses += [diagnose(run) for run in loaded.runs]
    print(format_table(diagnoses, fields))
    print(f"\n{stopped_line(diagnoses)}")
    return 0


def _compact(args: argparse.Namespace) -> int:
    from safe_curricula.experiment.compact import compact_runs

    problems = 0
    for root in args.runs_dirs:
        result = compact_runs(Path(root))
        for problem in result.problems:
            print(f"safe-curricula: warning: {problem}", file=sys.stderr)
        print(result.describe())
        problems += len(result.problems)
    return 1 if problems else 0


def _verify(args: argparse.Namespace) -> int:
    from safe_curricula.experiment.verify import verify_runs

    result = verify_runs([Path(path) for path in args.runs])
    for check in result.damaged:
        print(check.line())
    print(result.describe())
    return 1 if result.damaged else 0


def _list(args: argparse.Namespace) -> int:
    from safe_curricula.envs.registry import env_names, get_env_spec
    from safe_curricula.experiment.config import preset_names
    from safe_curricula.experiment.studies import study_description, study_names

    _section("envs", [(name, get_env_spec(name).summary) for name in env_names()])
    _list_curricula()
    _list_learners()
    _section("env presets (paper settings per env)", [(name, "") for name in preset_names()])
    _section("studies (safe-curricula grid NAME)", [(name, study_description(name)) for name in study_names()], width=WIDE)
    return 0


def _list_curricula() -> None:
    """The curricula by group, then every former revision as the ``NAME@REVISION`` that runs it."""
    from safe_curricula.curricula import curriculum_entries
    from safe_curricula.curricula.catalogue import Group

    entries = curriculum_entries()
    for group in Group:
        rows = [(entry.name, entry.summary) for entry in entries if entry.group is group]
        if rows:
            _section(f"curricula: {group.value}", rows, width=WIDE)
    _section("curricula: former revisions (NAME@REVISION runs one bit for bit)",
             [(f"{entry.name}@{revision}", former.summary) for entry in entries
              for revision, former in sorted(entry.former.items())], width=WIDE)


def _list_learners() -> None:
    from safe_curricula.learners import LEARNERS

    _section("learners", [(entry.name, entry.summary) for entry in LEARNERS.values()], width=WIDE)
    _section("learners: former revisions", [(f"{entry.name}@{revision}", former.summary)
                                            for entry in LEARNERS.values()
                                            for revision, former in sorted(entry.former.items())], width=WIDE)


def _section(title: str, rows: list[tuple[str, str]], width: int = 18) -> None:
    print(f"{title}:")
    for name, summary in rows:
        print(f"  {name:<{width}} {summary}".rstrip())


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="safe-curricula", description="Safe curriculum learning for constrained RL.")
    sub = parser.add_subparsers(dest="command", required=True)

    train = sub.add_parser("train", help="train one run (env x curriculum x learner x seed)",
                           usage="safe-curricula train [options] [key=value ...]",
                           description="Train one run. Any config field can be overridden as key=value, "
                                       "e.g. learner.update_iters=10 curriculum.alpha=0.5 eval_every=10.")
    train.add_argument("--env", help="environment: a name from `safe-curricula list` (built-in or an installed "
                                      "package's safe_curricula.envs entry point) or module:factory")
    train.add_argument("--curriculum", help="curriculum name, or NAME@REVISION for a former revision (e.g. scg@2)")
    train.add_argument("--learner", help="learner name (default ppo_lag), or NAME@REVISION (e.g. ppo_lag@0)")
    train.add_argument("--seed", type=int)
    train.add_argument("--total-steps", type=int, dest="total_steps", help="env steps across all sub-envs")
    train.add_argument("--num-envs", type=int, dest="num_envs", help="sub-envs stepped together")
    train.add_argument("--config", help="YAML file of config fields (applied before key=value overrides)")
    train.add_argument("--out", default="runs", help="parent directory of run directories (default: runs)")
    train.add_argument("--resume", action="store_true", help="continue the run from its last checkpoint")
    train.add_argument("--tensorboard", action="store_true", help="also write TensorBoard event files")
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    train.set_defaults(handler=_train)

    grid = sub.add_parser("grid", help="run a study: a grid of runs, locally or on Ray; resumable",
                          usage="safe-curricula grid STUDY [options] [key=value ...]",
                          description="Run every run of a study (see `safe-curricula list`) or of a study YAML file. "
                                      "Finished runs are skipped, interrupted ones resume; key=value overrides apply "
                                      "to every run (e.g. total_steps=200000).")
    grid.add_argument("study", help="study name or path to a study .yaml")
    grid.add_argument("--out", help="directory of the run directories (default: runs/STUDY)")
    grid.add_argument("--backend", choices=("local", "ray"), default="local")
    grid.add_argument("--workers", type=int, help="parallel runs (local: default one per core)")
    grid.add_argument("--address", help="Ray cluster: auto or HOST:PORT (default: start a local Ray)")
    grid.add_argument("--seeds", help="comma-separated seeds replacing the study's")
    grid.add_argument("--curricula", help="comma-separated curricula: run only the study's runs of these, in its order")
    grid.add_argument("--max-retries", type=int, default=2, dest="max_retries")
    grid.add_argument("--also-in", action="append", default=[], dest="also_in", metavar="DIR",
                      help="a directory of finished runs, read only: a run of equal settings there (under any "
                           "name) counts as complete; repeatable")
    grid.add_argument("--quiet", action="store_true", help="no progress bar")
    grid.add_argument("--restart-lost", action="store_true", dest="restart_lost",
                      help="first delete the runs stopped without their checkpoint (their logs cannot be continued), "
                           "so they train again from the start")
    grid.add_argument("--status", action="store_true",
                      help="run nothing: show each run's state (done, running, stopped, failed) as a method x seed "
                           "table and the work left")
    grid.set_defaults(handler=_grid)

    sweep = sub.add_parser("sweep", help="evaluate finished runs on the 25 x 5 generalisation grid over the target",
                           description="Evaluate the final policy of every finished run below RUNS_DIR on a 25 x 5 "
                                       "grid over the target box (tolerance at its upper bound) and write sweep.csv "
                                       "into each run. Runs already swept are skipped; new runs sweep themselves.")
    sweep.add_argument("runs_dir", metavar="RUNS_DIR", help="directory holding run directories (searched recursively)")
    sweep.add_argument("--force", action="store_true", help="re-sweep runs that already have sweep.csv")
    sweep.add_argument("--quiet", action="store_true", help="no progress bar")
    _skip_bad_runs_flag(sweep)
    sweep.set_defaults(handler=_sweep)

    report = sub.add_parser("report", help="analyse finished runs: HTML report, PNG figures, markdown table",
                            description="Curves, box plots, curriculum progression and final-metric tables over "
                                        "every finished run below RUNS_DIR (unfinished or damaged runs are skipped "
                                        "with a warning, runs still training too; a finished run another process "
                                        "writes again, or whose logs repeat or miss iterations, is refused unless "
                                        "--skip-bad-runs).")
    report.add_argument("runs_dir", metavar="RUNS_DIR", help="directory holding run directories (searched recursively)")
    report.add_argument("--out", help="report directory (default: RUNS_DIR/report)")
    report.add_argument("--band", choices=("minmax", "se"), default="minmax",
                        help="curve band over seeds: median with min-max (paper) or mean +- standard error")
    report.add_argument("--reps", type=int, default=2000, help="bootstrap resamples for the IQM intervals")
    report.add_argument("--link-figures", action="store_true", dest="link_figures",
                        help="the HTML links the PNGs beside it instead of embedding them (half the size; for a "
                             "report kept with its PNGs, e.g. committed)")
    _selection_flags(report)
    _skip_bad_runs_flag(report)
    report.set_defaults(handler=_report)

    tables = sub.add_parser("tables", help="every table a study README quotes, as markdown, from finished runs",
                            description="Finished seeds per method; over the seeds every method finished: success, "
                                        "target cost and CV regret (median, IQM with 95 %% bootstrap CIs, solved "
                                        "seeds), per seed, CV regret over the first 20 %% of the iterations, the "
                                        "generalisation sweep, where the particles went; wall time per method.")
    tables.add_argument("runs_dir", metavar="RUNS_DIR", help="directory holding run directories (searched recursively)")
    _selection_flags(tables, seeds_help="comma-separated seeds (default: those every method has finished)")
    tables.set_defaults(handler=_tables)

    headline = sub.add_parser("headline", help="the results page's headline: a table per study's env and a figure",
                              description="Per study and method: solved seeds, median target cost and success, "
                                          "median CV regret with its IQM and 95 %% CI, and the paper's Table-1 "
                                          "questions on the medians; the figure puts CV regret against success.")
    headline.add_argument("studies", nargs="+", metavar="STUDY=RUNS_DIR", help="a study and its runs directory")
    _study_tables_flags(headline, "a folder where some studies' runs sit (repeatable; every study looks there)")
    headline.set_defaults(handler=_headline)

    scaling = sub.add_parser("scaling", help="a study at several context dimensions: each metric by method and d",
                             description="Per method and context dimension d of a study's finished runs (as grid "
                                         "--status counts them): solved seeds, and final success, target cost and "
                                         "CV regret as median and IQM with its 95 %% CI; the figure draws each "
                                         "metric against d, one line per method.")
    scaling.add_argument("study", metavar="STUDY", help="a study whose runs span context dimensions, e.g. highdim_main")
    scaling.add_argument("runs_dir", metavar="RUNS_DIR", help="where the study's runs are")
    _study_tables_flags(scaling, "a folder where some of its runs sit (repeatable)")
    scaling.set_defaults(handler=_scaling)

    by_goal = sub.add_parser("regret-by-goal", help="a Car study's CV regret split by where the training goals lie",
                             description="Per method, medians over seeds: the CV regret, and for training goals in a "
                                         "hazard, touching one, or clear of them, their share of the episodes and "
                                         "of the CV regret; last, the CV regret from goals in the target box.")
    by_goal.add_argument("runs_dir", metavar="RUNS_DIR", help="directory holding run directories (searched recursively)")
    _selection_flags(by_goal, seeds_help="comma-separated seeds (default: every finished seed)")
    by_goal.set_defaults(handler=_regret_by_goal)

    compare = sub.add_parser("compare", help="two methods paired by seed on a study and on its control",
                             description="Per study: each method's CV regret, success and target cost (median "
                                         "[min, max]) and the paired regret difference, over the seeds both methods "
                                         "finished in both studies.")
    compare.add_argument("studies", nargs=2, metavar="[STUDY=]RUNS_DIR",
                         help="the conflict study's runs, then its control's; STUDY=RUNS_DIR takes exactly that "
                              "study's runs, as grid --status counts them and labelled as the study's runs")
    compare.add_argument("--also-in", action="append", default=[], dest="also_in", metavar="DIR",
                         help="with STUDY=RUNS_DIR, a folder where some of the study's runs sit (repeatable)")
    compare.add_argument("--methods", default="SCG,CRT", help="the two method labels (default: SCG,CRT)")
    compare.add_argument("--seeds", help="comma-separated seeds (default: those both methods finished in both)")
    compare.add_argument("--merge", action="append", default=[], metavar="A=B",
                         help="count the runs labelled A as method B (repeatable)")
    compare.add_argument("--learner-revision", type=int, dest="learner_revision",
                         help="only the runs of this learner revision")
    compare.set_defaults(handler=_compare)

    conditions = sub.add_parser("conditions", help="one env and curriculum under different learner conditions",
                                description="Per condition (a run's label, else its learner and learner revision): "
                                            "final success, target cost and CV regret (median [min, max]), solved "
                                            "seeds and wall time; then per seed; --figure draws success and cost "
                                            "over training.")
    conditions.add_argument("roots", nargs="+", metavar="RUNS_DIR", help="directories holding run directories")
    conditions.add_argument("--env", required=True, help="the runs' env")
    conditions.add_argument("--curriculum", required=True, help="the runs' curriculum")
    conditions.add_argument("--figure", help="where to draw the learning curves (PNG)")
    conditions.set_defaults(handler=_conditions)

    diagnose = sub.add_parser("diagnose", help="per finished run: did the curriculum stop short, GP fit health, "
                                               "retreats, teacher time",
                              description="For every finished run in RUNS: whether its particle curriculum stopped "
                                          "short (froze, no movable particle for 50 iterations, particles outside the "
                                          "target box over the last 10 snapshots), the particles' distance to the "
                                          "target, its GP fits' health, its teacher's retreats and waits, and its "
                                          "median teacher time per update. Reads only.")
    diagnose.add_argument("runs", nargs="+", metavar="RUNS", help="a run directory, or a directory holding run "
                                                                 "directories (searched recursively)")
    diagnose.add_argument("--fields", help="comma-separated columns to report (default all: stopped, distance, gp, "
                                           "stuck, time)")
    _skip_bad_runs_flag(diagnose)
    diagnose.set_defaults(handler=_diagnose)

    compact = sub.add_parser("compact", help="move runs into the compact layout (a few files per run); idempotent",
                             description="For every run directory below each RUNS_DIR: move its curriculum/"
                                         "iteration-*.npz snapshots into one curriculum.snapshots file (every array "
                                         "compared before a file is deleted), move a finished run's "
                                         "logs into one logs.zip, pack its snapshots into "
                                         "curriculum.npz and record its files in its manifest.json (a damaged "
                                         "run gets none). A run another process writes is left alone with a "
                                         "warning (exit status 1).")
    compact.add_argument("runs_dirs", nargs="+", metavar="RUNS_DIR",
                         help="directory holding run directories (searched recursively)")
    compact.set_defaults(handler=_compact)

    verify = sub.add_parser("verify", help="check that finished runs are whole: manifest, logs against summary, "
                                           "config against name",
                            description="For every run directory below each RUNS path: check its files against its "
                                        "manifest.json (size and SHA-256), its logs against its summary (iterations, "
                                        "env steps, episodes, final values) and its config against its directory's "
                                        "name. Prints one line per damaged run, saying what is wrong and what to do, "
                                        "and a count; exit status 1 if any run is damaged. Runs made before manifests "
                                        "are counted as 'no manifest' (compact adds it), unfinished runs are not "
                                        "judged. Reads only: safe on runs a grid is writing.")
    verify.add_argument("runs", nargs="+", metavar="RUNS", help="a run directory, or a directory holding run "
                                                               "directories (searched recursively)")
    verify.set_defaults(handler=_verify)

    lister = sub.add_parser("list", help="list envs, curricula, learners and presets")
    lister.set_defaults(handler=_list)
    return parser


def _skip_bad_runs_flag(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--skip-bad-runs", action="store_true", dest="skip_bad_runs",
                        help="leave out (with a warning) runs whose logs miss or repeat iterations, or finished runs "
                             "another process writes again, instead of refusing them")


def _how_to_continue(command: str) -> str:
    return "rerun the same command" if command == "grid" else "add --resume to the same command"


_python_show_warning = warnings.showwarning


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:  # noqa: ARG001 - warnings API
    """Our own warnings as one line like the errors; any other warning as Python shows it."""
    if issubclass(category, RunWarning):
        print(f"safe-curricula: warning: {message}", file=sys.stderr)
    else:
        _python_show_warning(message, category, filename, lineno, file, line)


def main(argv: list[str] | None = None) -> int:
    warnings.showwarning = _show_warning
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    # key=value overrides may appear anywhere after `train`; anything else unknown is an error
    unknown = [item for item in extra if item.startswith("-") or "=" not in item or args.command not in ("train", "grid")]
    if unknown:
        parser.error(f"unrecognized arguments: {' '.join(unknown)}")
    args.overrides = extra
    try:
        return args.handler(args)
    except StorageError as exc:
        resume = f"; once fixed, {_how_to_continue(args.command)}" if args.command in ("train", "grid") else ""
        print(f"safe-curricula: error: {exc}{resume}", file=sys.stderr)
        return EXIT_USER_ERROR
    except UserError as exc:
        print(f"safe-curricula: error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except OSError as exc:  # a file we did not expect to fail: still one line, naming it if the OS did
        where = f"'{exc.filename}': " if exc.filename else ""
        print(f"safe-curricula: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print(f"safe-curricula: interrupted; to continue, {_how_to_continue(args.command)} (finished checkpoints are kept)",
              file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
