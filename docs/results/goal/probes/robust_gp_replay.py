"""Replay a committed Goal run's teacher signals through the particle teacher's GPs, raw and compressed.

One-off probe behind a finding of its README, kept to reproduce it; not a diagnostic (those are
``safe_curricula.analysis``'s, e.g. ``safe-curricula diagnose``), so it may break when internals move.

Issue 25, cause 2: on Safety-Goal a few episodes parked in a hazard (teacher costs in the hundreds,
NaiveSafeCURROT's penalised returns down to -977) drove the GPs into flat or spike fits. The guard
``gp_robust_scale`` fits the GPs on the signal compressed around its threshold
(``curricula.particles.signals.compress``). This probe asks whether that guard keeps the fits sound
on the signals a real run produced, not only in the scripted harness.

The run's training episodes (context, teacher return and cost) are read from its
``curriculum.snapshots`` in order. Every ``episodes_per_update`` episodes, as the teacher refits,
both GP variants are refitted (warm-started, the teacher's Adam steps) on the last
``2 * num_particles`` episodes: a stand-in for the teacher's success and fail buffers, which only
the run's checkpoint held (not committed). Each fit is then scored on the *next* batch of episodes,
which it has not seen: the share whose side of the threshold (return >= delta, cost <= delta_c) the
GP mean gets right, against the share a constant guess of the window's majority side gets right.
A fit counts as a spike when its lengthscale is under 1 % of the context box's smallest side, as
flat when over 10 times its largest side.

    python docs/results/goal/probes/robust_gp_replay.py docs/results/goal/runs/goal-naive_safe_currot-ppo_lag-s*
    python docs/results/goal/probes/robust_gp_replay.py docs/results/goal/runs/goal-scg-ppo_lag-s* --scale 0.25
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from safe_curricula.curricula import make_curriculum
from safe_curricula.curricula.gp import ExactGP
from safe_curricula.curricula.particles.signals import compress
from safe_curricula.envs.registry import curriculum_task
from safe_curricula.experiment.config import read_run_config
from safe_curricula.experiment.snapshots import run_snapshots


@dataclass
class Score:
    """One GP variant's record over a run's refits."""

    correct: list[float] = field(default_factory=list)
    spikes: int = 0
    flats: int = 0
    fits: int = 0

    def add(self, gp: ExactGP, accuracy: float, box: np.ndarray) -> None:
        length = gp.hyperparameters.lengthscale
        self.fits += 1
        self.spikes += length < 0.01 * box.min()
        self.flats += length > 10.0 * box.max()
        self.correct.append(accuracy)

    def line(self) -> str:
        return (f"next-batch side accuracy {np.mean(self.correct):.2f}, spike fits {self.spikes / self.fits:.0%}, "
                f"flat fits {self.flats / self.fits:.0%}")


def episodes(run_dir: Path) -> dict[str, np.ndarray]:
    """The run's training episodes in order, from its snapshot traces."""
    arrays = [snapshot.arrays() for snapshot in run_snapshots(run_dir).values()]
    keys = ("trace_context", "trace_teacher_return", "trace_teacher_cost")
    return {key: np.concatenate([a[key] for a in arrays if key in a]) for key in keys}


def signals(run_dir: Path) -> tuple[list[tuple[str, np.ndarray, float, bool]], np.ndarray, np.ndarray, int, int]:
    """Per GP the teacher uses: (name, signal per episode, threshold, upper); contexts; box; batch; window."""
    cfg = read_run_config(run_dir / "config.yaml")
    task = curriculum_task(cfg.env)
    teacher = make_curriculum(cfg.curriculum, task, 0, cfg.curriculum_params)
    rules, config = teacher.rules, teacher.config
    data = episodes(run_dir)
    used = []
    if rules.delta is not None:
        used.append(("return", data["trace_teacher_return"] - rules.cost_penalty * data["trace_teacher_cost"],
                     rules.delta, False))
    if rules.delta_c is not None:
        used.append(("cost", data["trace_teacher_cost"], rules.delta_c, True))
    box = np.asarray(task.space.bounds.high) - np.asarray(task.space.bounds.low)
    return used, data["trace_context"], box, config.episodes_per_update, 2 * config.num_particles


def replay(signal: np.ndarray, contexts: np.ndarray, threshold: float, upper: bool, box: np.ndarray,
           batch: int, window: int, scale: float) -> tuple[dict[str, Score], float]:
    """Each variant's score, and the next-batch accuracy of the window's majority side (the baseline)."""
    gps = {"raw": ExactGP(), f"compressed (s={scale:g})": ExactGP()}
    scores = {name: Score() for name in gps}
    side = (lambda v: v <= threshold) if upper else (lambda v: v >= threshold)  # noqa: E731
    majority = []
    for end in range(batch, len(signal) - batch + 1, batch):
        start = max(0, end - window)
        x, y = contexts[start:end], signal[start:end]
        nxt = slice(end, end + batch)
        truth = side(signal[nxt])
        majority.append(np.mean(truth == (side(y).mean() >= 0.5)))
        for name, gp in gps.items():
            gp.fit(x, y if name == "raw" else compress(y, threshold, scale))
            # compress maps the threshold to itself, so both variants' means are tested against it alike
            scores[name].add(gp, float(np.mean(side(gp.predict(contexts[nxt])) == truth)), box)
    return scores, float(np.mean(majority))


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("runs", type=Path, nargs="+")
    parser.add_argument("--scale", type=float, default=0.25, help="gp_robust_scale of the compressed variant")
    args = parser.parse_args(argv)
    for run in args.runs:
        used, contexts, box, batch, window = signals(run)
        for name, signal, threshold, upper in used:
            scores, majority = replay(signal, contexts, threshold, upper, box, batch, window, args.scale)
            print(f"{run.name} {name} GP ({len(signal)} episodes, min {signal.min():.0f}, max {signal.max():.0f}; "
                  f"majority guess {majority:.2f})")
            for variant, score in scores.items():
                print(f"    {variant:18s} {score.line()}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
