"""Command line: ``safe-curricula train | eval | list``.

Every user mistake (unknown name, bad value, malformed YAML, missing or corrupt checkpoint) is
printed as one line naming the problem, with exit status 2; nothing finished is overwritten.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from safe_curricula.errors import UserError

EXIT_USER_ERROR = 2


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


def _list(args: argparse.Namespace) -> int:
    from safe_curricula.curricula import curriculum_entries
    from safe_curricula.envs.registry import env_names, get_env_spec
    from safe_curricula.experiment.config import preset_names
    from safe_curricula.learners import LEARNERS

    print("envs:")
    for name in env_names():
        print(f"  {name:<18} {get_env_spec(name).summary}")
    print("curricula:")
    for entry in curriculum_entries():
        print(f"  {entry.name:<18} {entry.summary}")
    print("learners:")
    for entry in LEARNERS.values():
        print(f"  {entry.name:<18} {entry.summary}")
    print("presets (per env):")
    for name in preset_names():
        print(f"  {name}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="safe-curricula", description="Safe curriculum learning for constrained RL.")
    sub = parser.add_subparsers(dest="command", required=True)

    train = sub.add_parser("train", help="train one run (env x curriculum x learner x seed)",
                           usage="safe-curricula train [options] [key=value ...]",
                           description="Train one run. Any config field can be overridden as key=value, "
                                       "e.g. learner.update_iters=10 curriculum.alpha=0.5 eval_every=10.")
    train.add_argument("--env", help="environment name (see `safe-curricula list`)")
    train.add_argument("--curriculum", help="curriculum name")
    train.add_argument("--learner", help="learner name (default ppo_lag)")
    train.add_argument("--seed", type=int)
    train.add_argument("--total-steps", type=int, dest="total_steps", help="env steps across all sub-envs")
    train.add_argument("--num-envs", type=int, dest="num_envs", help="sub-envs stepped together")
    train.add_argument("--config", help="YAML file of config fields (applied before key=value overrides)")
    train.add_argument("--out", default="runs", help="parent directory of run directories (default: runs)")
    train.add_argument("--resume", action="store_true", help="continue the run from its last checkpoint")
    train.add_argument("--tensorboard", action="store_true", help="also write TensorBoard event files")
    train.add_argument("--quiet", action="store_true", help="no progress bar")
    train.set_defaults(handler=_train)

    lister = sub.add_parser("list", help="list envs, curricula, learners and presets")
    lister.set_defaults(handler=_list)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    # key=value overrides may appear anywhere after `train`; anything else unknown is an error
    unknown = [item for item in extra if item.startswith("-") or "=" not in item or args.command != "train"]
    if unknown:
        parser.error(f"unrecognized arguments: {' '.join(unknown)}")
    args.overrides = extra
    try:
        return args.handler(args)
    except UserError as exc:
        print(f"safe-curricula: error: {exc}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print("safe-curricula: interrupted; resume with --resume (finished checkpoints are kept)", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
