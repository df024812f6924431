"""Finished runs of equal settings under another name: a study's run that is already done elsewhere.

A run directory is named after its config as spelled (:meth:`RunConfig.digest`), so a run made
under a former or legacy name (``scg_guarded_mean``, which is ``scg`` revision 6's teacher) has
another directory than the study's run of the same settings. :class:`EquivalentRuns` finds such a
run by :meth:`RunConfig.settings_digest` in the study's output directory and in read-only ones
(``grid --also-in``), so that ``grid`` does not train it again and ``grid --status`` counts it,
while every committed run keeps its own name. Only a finished run that passes ``verify`` counts.
"""

from __future__ import annotations

from pathlib import Path
from typing import Iterable

from safe_curricula.errors import ConfigError
from safe_curricula.experiment.config import RunConfig, read_run_config
from safe_curricula.experiment.verify import check_run


class EquivalentRuns:
    """The finished run directories under ``dirs``, looked up by settings digest (indexed once, lazily)."""

    def __init__(self, dirs: Iterable[Path]) -> None:
        self.dirs = [Path(d) for d in dirs]
        self._index: dict[str, list[Path]] | None = None

    def find(self, cfg: RunConfig) -> Path | None:
        """A whole finished run of ``cfg``'s settings under another name or in another directory, or None.

        Callers ask only when the run's own directory is not whole, so that one never answers.
        """
        for path in self._indexed().get(cfg.settings_digest(), ()):
            if check_run(path).whole:
                return path
        return None

    def _indexed(self) -> dict[str, list[Path]]:
        if self._index is None:
            self._index = {}
            for path in self._finished_dirs():
                try:
                    digest = read_run_config(path / "config.yaml").settings_digest()
                except ConfigError:
                    continue  # not readable as a run config: never an equivalent of anything
                self._index.setdefault(digest, []).append(path)
        return self._index

    def _finished_dirs(self) -> list[Path]:
        return [child for root in self.dirs if root.is_dir() for child in sorted(root.iterdir())
                if (child / "summary.json").is_file() and (child / "config.yaml").is_file()]


def describe(path: Path, out: Path) -> str:
    """Where an equivalent run is, relative to the study's output directory when it is inside it."""
    try:
        return str(path.relative_to(out))
    except ValueError:
        return str(path)
