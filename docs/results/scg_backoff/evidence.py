"""Issue 36's evidence for ``stuck_backoff: 2``: per seed and summary tables against revision 3.

One study's tables as its README quotes them, kept to regenerate them; not a diagnostic (on your
own runs: ``safe-curricula diagnose``), so it may break when internals move.

Usage: python docs/results/scg_backoff/evidence.py --env maze   (or --env goal)

Three variants, each a finished run at the env's full budget: "backoff" (``scg`` with
``stuck_backoff: 2``, in ``runs/``), "r3" (revision 3's committed evidence runs, made as
``scg_guarded_mean`` on an earlier install) and "r3 today" (``scg`` as it is, re-run in ``runs/``
on today's install where the two differ). Per run: final success / target cost (stochastic
policy on the target contexts) / CV regret / CV regret over iterations 1-100 / retreats / how it
stopped short (``safe_curricula.analysis.diagnose.stop_short``); "solved" is success >= 0.95 at a
target cost of exactly 0.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from safe_curricula.analysis.diagnose import finished_runs, stop_short

HERE = Path(__file__).resolve().parent
RESULTS = HERE.parent
#: revision 3's committed evidence runs per env (made as scg_guarded_mean)
REVISION_3 = {"maze": [RESULTS / "maze" / "runs", RESULTS / "scg_r3" / "maze_runs"], "goal": [RESULTS / "goal" / "runs"]}
EARLY = 100


def variant(run, committed: bool) -> str | None:
    if committed:
        return "r3" if run.curriculum == "scg_guarded_mean" else None
    if run.curriculum != "scg":
        return None
    return "backoff" if (run.config.get("curriculum_params") or {}).get("stuck_backoff") == 2 else "r3 today"


def rows(env: str) -> list[dict]:
    found = []
    sources = [(HERE / "runs", False), *((folder, True) for folder in REVISION_3[env])]
    for folder, committed in sources:
        for run in finished_runs(folder, env):
            name = variant(run, committed)
            if name is None:
                continue
            final = run.summary["final_eval"]["stochastic"]
            stops = stop_short(run)
            retreats = run.metrics["curriculum_stuck_resets"].to_numpy(dtype=float)
            found.append({"variant": name, "seed": run.seed, "success": final["success"], "cost": final["cost"],
                          "regret": run.summary["cv_regret"], "early": float(run.metrics["cv_regret"].iloc[EARLY - 1]),
                          "retreats": int(np.nanmax(retreats)), "stops": ", ".join(stops.stops) if stops else ""})
    return found


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", required=True, choices=sorted(REVISION_3))
    found = rows(parser.parse_args().env)
    names = [name for name in ("backoff", "r3 today", "r3") if any(r["variant"] == name for r in found)]
    cells = {(r["variant"], r["seed"]): r for r in found}
    print("| seed | " + " | ".join(names) + " |\n|---|" + "---|" * len(names))
    for seed in sorted({r["seed"] for r in found}):
        line = []
        for name in names:
            r = cells.get((name, seed))
            line.append("" if r is None else f"{r['success']:.2f} / {r['cost']:.2f} / {r['regret']:.0f} / {r['early']:.0f} "
                                              f"/ {r['retreats']} / {r['stops'] or 'none'}")
        print(f"| {seed} | " + " | ".join(line) + " |")
    print("\n| variant | seeds | solved | stopped short | median CV regret | median CV regret, iterations 1-100 |")
    print("|---|---|---|---|---|---|")
    for name in names:
        mine = [r for r in found if r["variant"] == name]
        solved = sum(r["success"] >= 0.95 and r["cost"] == 0 for r in mine)
        print(f"| {name} | {len(mine)} | {solved} | {sum(bool(r['stops']) for r in mine)} | "
              f"{np.median([r['regret'] for r in mine]):.0f} | {np.median([r['early'] for r in mine]):.0f} |")


if __name__ == "__main__":
    main()
