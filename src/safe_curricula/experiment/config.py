"""Run configuration: a frozen dataclass resolved from an env preset plus overrides, then validated.

Resolution order: the env's preset (``presets/<env>.yaml``: loop settings, and learner
hyperparameters from the paper's tables under ``learner_defaults`` — ``common`` for every learner
plus one section per learner name), then a user YAML file, then ``key=value`` overrides from the command line
(``learner.x=..`` and ``curriculum.x=..`` reach into ``learner_params`` / ``curriculum_params``). The resolved config is written to the
run directory and its hash names the run, so a run is reproducible from its config and seed.
"""

from __future__ import annotations

import hashlib
import json
import warnings
from dataclasses import dataclass, field, replace
from functools import cached_property
from importlib import resources
from pathlib import Path
from typing import Any, Mapping

import numpy as np
import yaml

from safe_curricula.config_util import build_dataclass, check, coerce, split_spelling, to_plain
from safe_curricula.errors import ConfigError, DeprecatedNameWarning


@dataclass(frozen=True)
class RunConfig:
    """One training run: which env, curriculum and learner, the budget, and the loop schedule.

    ``num_envs`` sub-envs are stepped together to amortise the jitted acting call; the budget
    (``total_steps``) and ``learner.steps_per_epoch`` count env steps across all sub-envs, so the
    meaning of a budget never changes with ``num_envs`` (the paper's protocol is ``num_envs=1``).
    """

    env: str = "maze"
    curriculum: str = "default"
    learner: str = "ppo_lag"
    seed: int = 0
    total_steps: int = 2_000_000
    num_envs: int = 8
    steps_per_iteration: int = 4000
    eval_every: int = 5
    eval_deterministic: bool = True
    tensorboard: bool = False
    learner_params: dict = field(default_factory=dict)
    curriculum_params: dict = field(default_factory=dict)
    #: keyword arguments of the env's vector factory, e.g. ``push_objective: box_to_goal``
    env_params: dict = field(default_factory=dict)
    #: method name shown in reports (e.g. "SCG alpha=0.5" in a sweep); empty means the curriculum's
    #: name. Cosmetic, so it is left out of the run's hash and name.
    label: str = ""
    #: behaviour version of the curriculum's preset, copied from its registry entry by
    #: :func:`resolve_config`: a preset whose defaults change gets a new revision, so its runs get a
    #: new hash instead of being mistaken for finished runs of the old code. Left out of the hash
    #: while 0, so runs made before revisions existed keep their names.
    curriculum_revision: int = 0
    #: the same for the learner (:mod:`safe_curricula.learners`): 1 is OmniSafe's PPOLag, 0 the
    #: learner before it (``ppo_lag_r0``). Left out of the hash while 0.
    learner_revision: int = 0

    def __post_init__(self) -> None:
        check(self.seed >= 0, "seed", "must be >= 0")
        check(self.total_steps > 0, "total_steps", "must be > 0")
        check(self.num_envs >= 1, "num_envs", "must be >= 1")
        check(self.steps_per_iteration > 0, "steps_per_iteration", "must be > 0")
        check(self.eval_every >= 1, "eval_every", "must be >= 1 (iterations)")

    @cached_property
    def learner_settings(self) -> Any:
        """The learner's config dataclass built from ``learner_params``, once per run config (it is
        frozen), so the schedule check, the trainer and the sweep read one object: a config from
        :func:`resolve_config` holds the one the check was made on."""
        from safe_curricula.learners import learner_config

        return learner_config(self.learner, self.learner_params)

    def with_learner_settings(self, settings: Any) -> "RunConfig":
        """This config with ``learner_params`` the fields of ``settings`` (the learner's built config,
        defaults filled in), and ``settings`` as its :attr:`learner_settings`, not built again."""
        cfg = replace(self, learner_params=to_plain(settings))
        cfg.__dict__["learner_settings"] = settings  # where cached_property keeps its value
        return cfg

    def run_name(self) -> str:
        from safe_curricula.envs.registry import env_slug

        return f"{env_slug(self.env)}-{self.curriculum}-{self.learner}-s{self.seed}-{self.digest()[:8]}"

    def digest(self) -> str:
        fields = to_plain(self)
        fields.pop("label")
        for revision in ("curriculum_revision", "learner_revision"):
            if not fields[revision]:
                fields.pop(revision)
        text = json.dumps(fields, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()

    def settings_digest(self) -> str:
        """A hash of what the run does rather than of how it was spelled (:meth:`digest` names the run).

        The curriculum enters as its :func:`~safe_curricula.curricula.catalogue.curriculum_identity`,
        a legacy learner name as the learner it is and the env as the env it runs step for step
        (:func:`~safe_curricula.envs.registry.env_identity`: ``highdim_d3`` is the maze), so a run made
        under a former, legacy or other name counts for a study's run of equal settings (``grid``,
        ``grid --status``), while every run keeps its own name and directory.
        """
        from safe_curricula.curricula.catalogue import curriculum_identity
        from safe_curricula.envs.registry import env_identity
        from safe_curricula.learners import LEGACY_LEARNERS

        fields = to_plain(self)
        for key in ("label", "curriculum", "curriculum_revision", "curriculum_params"):
            fields.pop(key)
        fields["env"] = env_identity(self.env)
        fields["curriculum"] = curriculum_identity(self.curriculum, self.curriculum_revision, self.curriculum_params)
        fields["learner"] = split_spelling(LEGACY_LEARNERS.get(self.learner, self.learner), "learner")[0]
        text = json.dumps(fields, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()


#: ``learner.x=1`` on the command line means ``learner_params: {x: 1}`` (``learner`` is the name);
#: likewise ``curriculum.x`` and ``env.x``.
SECTIONS = {"learner": "learner_params", "curriculum": "curriculum_params", "env": "env_params"}

#: libyaml's safe loader when PyYAML has it: the pure-Python one takes 5 ms a config, and
#: ``verify`` reads the config of every run of a results tree (hundreds).
YAML_LOADER = getattr(yaml, "CSafeLoader", yaml.SafeLoader)


def preset_names() -> list[str]:
    return sorted(p.name[: -len(".yaml")] for p in resources.files(__package__).joinpath("presets").iterdir() if p.name.endswith(".yaml"))


def load_yaml(path: Path | str, what: str) -> dict[str, Any]:
    """Read a YAML mapping; any problem becomes a one-line ConfigError naming the file."""
    try:
        text = Path(path).read_text()
    except OSError as exc:
        raise ConfigError(f"cannot read {what} '{path}': {exc.strerror}") from None
    try:
        data = yaml.load(text, Loader=YAML_LOADER)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" at line {mark.line + 1}" if mark else ""
        raise ConfigError(f"malformed YAML in {what} '{path}'{where}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ConfigError(f"{what} '{path}' must contain a mapping of config keys")
    return data


def env_preset(env: str) -> dict[str, Any]:
    path = resources.files(__package__).joinpath("presets").joinpath(f"{env}.yaml")
    if not path.is_file():
        return {}
    return load_yaml(Path(str(path)), f"preset for env '{env}'")


def parse_overrides(pairs: list[str]) -> dict[str, Any]:
    """``["learner.update_iters=10", "num_envs=4"]`` -> nested mapping (values parsed as YAML)."""
    nested: dict[str, Any] = {}
    for pair in pairs:
        if "=" not in pair:
            raise ConfigError(f"override '{pair}' must look like key=value")
        key, raw = pair.split("=", 1)
        try:
            value = yaml.safe_load(raw) if raw else ""
        except yaml.YAMLError:
            value = raw
        target = nested
        parts = key.strip().split(".")
        parts[0] = SECTIONS.get(parts[0], parts[0]) if len(parts) > 1 else parts[0]
        for part in parts[:-1]:
            target = target.setdefault(part, {})
            if not isinstance(target, dict):
                raise ConfigError(f"override '{pair}' conflicts with another override of '{part}'")
        target[parts[-1]] = value
    return nested


def _merge(base: dict[str, Any], extra: Mapping[str, Any]) -> dict[str, Any]:
    merged = dict(base)
    for key, value in extra.items():
        if isinstance(value, Mapping) and isinstance(merged.get(key), Mapping):
            merged[key] = _merge(dict(merged[key]), value)
        else:
            merged[key] = value
    return merged


def resolve_config(
    base: Mapping[str, Any] | None = None, overrides: Mapping[str, Any] | None = None
) -> RunConfig:
    """Merge the env preset, ``base`` and ``overrides`` into a validated :class:`RunConfig`.

    ``made_as`` (a study's run entry may carry it) names the legacy name its committed runs were
    made under: the entry spells what that name ran, and resolves to its runs' names, silently.
    """
    from safe_curricula.envs.registry import get_env_spec

    raw = _merge(dict(base or {}), dict(overrides or {}))
    made_as = raw.pop("made_as", None)
    env = coerce(str, raw.get("env", RunConfig.env), "env")
    spec = get_env_spec(env)  # unknown env -> clear error before anything else
    preset = env_preset(spec.preset or env)
    learner_defaults = preset.pop("learner_defaults", {})
    raw = _merge(preset, raw)
    with warnings.catch_warnings():
        if made_as is not None:
            raw = _made_as(raw, coerce(str, made_as, "made_as"))
            warnings.simplefilter("ignore", DeprecatedNameWarning)
        names, entry = _names(raw)
        section = learner_defaults.get(entry.name, {})
        learner_params = _merge(_merge(learner_defaults.get("common", {}), section), entry.fixed)
        cfg = build_dataclass(RunConfig, {**raw, **names, "learner_params": _merge(learner_params, raw.get("learner_params") or {})})
        cfg = cfg.with_learner_settings(entry.config(cfg.learner_params))
        validate_schedule(cfg)
        _validate_by_building(cfg)
    return cfg


def _names(raw: Mapping[str, Any]) -> tuple[dict[str, Any], Any]:
    """The curriculum and learner names and revisions a run records, and its learner's entry.

    ``scg@2`` records ``scg`` at revision 2. A config that records a revision (an old run's
    ``config.yaml``) must spell the curriculum or learner of that revision: otherwise it is refused,
    naming the spelling that runs it.
    """
    from safe_curricula.curricula.registry import resolve_curriculum, spelling
    from safe_curricula.learners import LEARNERS, LEGACY_LEARNERS, learner_entry

    curriculum, curriculum_revision = resolve_curriculum(coerce(str, raw.get("curriculum", RunConfig.curriculum), "curriculum"))
    learner = coerce(str, raw.get("learner", RunConfig.learner), "learner")
    entry = learner_entry(learner)
    names = {"curriculum": curriculum, "curriculum_revision": curriculum_revision,
             "learner": learner if learner in LEGACY_LEARNERS else entry.name, "learner_revision": entry.revision}
    checks = (("curriculum", curriculum, curriculum_revision, lambda rev: spelling(curriculum, rev)),
              ("learner", entry.name, entry.revision, lambda rev: entry.name if rev == LEARNERS[entry.name].revision
               else f"{entry.name}@{rev}"))
    for kind, name, runs, spell in checks:
        recorded = coerce(int, raw.get(f"{kind}_revision", runs), f"{kind}_revision")
        if recorded != runs:
            raise ConfigError(f"{kind}_revision: the config records {kind} '{name}' revision {recorded}, but "
                              f"'{raw[kind]}' runs revision {runs}; spell the {kind} '{spell(recorded)}' to run "
                              f"revision {recorded}")
    return names, entry


def _made_as(raw: dict[str, Any], name: str) -> dict[str, Any]:
    """``raw`` with the legacy curriculum or learner ``name`` in place of the spelling it gives."""
    from safe_curricula.curricula.catalogue import LEGACY
    from safe_curricula.learners import LEGACY_LEARNERS

    if name in LEGACY_LEARNERS:
        if raw.get("learner") != LEGACY_LEARNERS[name]:
            raise ConfigError(f"made_as: '{name}' is learner '{LEGACY_LEARNERS[name]}', not '{raw.get('learner')}'")
        return {**raw, "learner": name}
    if name not in LEGACY:
        raise ConfigError(f"made_as: '{name}' is no legacy name (known: {', '.join(sorted({**LEGACY, **LEGACY_LEARNERS}))})")
    spelled, settings = LEGACY[name]
    params = dict(raw.get("curriculum_params") or {})
    if raw.get("curriculum") != spelled or any(params.get(key) != value for key, value in settings.items()):
        wanted = " ".join([spelled, *(f"curriculum.{key}={value}" for key, value in settings.items())])
        raise ConfigError(f"made_as: '{name}' ran {wanted}, not what this entry spells")
    rest = {key: value for key, value in params.items() if key not in settings}
    return {**raw, "curriculum": name, "curriculum_params": rest}


#: (env, curriculum, curriculum_params, env_params) combinations that :func:`_validate_by_building` passed
_BUILT_OK: set[str] = set()


def _validate_by_building(cfg: RunConfig) -> None:
    """Build the curriculum and one sub-env, so an unknown name or a bad parameter fails here, in one line.

    Building is the only check that also covers a user's registered curriculum or env. Validity does
    not depend on the seed, so runs that differ only in seed are checked once per process: a 45-run
    Car study would otherwise build 45 curricula (GoalGAN compiles its networks) and 45 MuJoCo envs
    before a grid, or its ``--status``, could start.
    """
    from safe_curricula.curricula.registry import build_curriculum
    from safe_curricula.envs.registry import get_env_spec

    key = json.dumps([cfg.env, cfg.curriculum, cfg.curriculum_revision, to_plain(cfg.curriculum_params), to_plain(cfg.env_params)], sort_keys=True)
    if key in _BUILT_OK:
        return
    build_curriculum(cfg.curriculum, cfg.curriculum_revision, get_env_spec(cfg.env).task, cfg.seed, cfg.curriculum_params)
    validate_env_params(cfg)
    _BUILT_OK.add(key)


def validate_env_params(cfg: RunConfig) -> None:
    """Build one sub-env with ``env_params`` so a bad env option fails here, in one line."""
    from safe_curricula.envs.registry import get_env_spec

    try:
        env = get_env_spec(cfg.env).make_vector(1, seed=0, **cfg.env_params)
    except TypeError as exc:
        raise ConfigError(f"env '{cfg.env}' does not take env_params {sorted(cfg.env_params)}: {exc}") from None
    except ValueError as exc:
        raise ConfigError(f"env_params of env '{cfg.env}': {exc}") from None
    env.close()


def validate_schedule(cfg: RunConfig) -> None:
    """Epochs, iterations and sub-envs must tile the budget exactly, so no step is lost or added."""
    epoch = cfg.learner_settings.steps_per_epoch
    if epoch % cfg.num_envs:
        raise ConfigError(f"learner.steps_per_epoch ({epoch}) must be divisible by num_envs ({cfg.num_envs})")
    if cfg.steps_per_iteration % epoch:
        raise ConfigError(f"steps_per_iteration ({cfg.steps_per_iteration}) must be a multiple of learner.steps_per_epoch ({epoch})")
    if cfg.total_steps % cfg.steps_per_iteration:
        raise ConfigError(f"total_steps ({cfg.total_steps}) must be a multiple of steps_per_iteration ({cfg.steps_per_iteration})")


def write_config(cfg: RunConfig, path: Path) -> None:
    from safe_curricula.experiment.io import atomic_write_text

    atomic_write_text(path, yaml.safe_dump(to_plain(cfg), sort_keys=False))


def read_run_config(path: Path) -> RunConfig:
    return build_dataclass(RunConfig, load_yaml(path, "run config"))


def seeds_for(seed: int) -> dict[str, int]:
    """Independent streams for env, curriculum, learner and evaluation, derived from one seed."""
    children = np.random.SeedSequence(seed).spawn(4)
    names = ("env", "curriculum", "learner", "eval")
    return {name: int(child.generate_state(1)[0]) for name, child in zip(names, children)}
