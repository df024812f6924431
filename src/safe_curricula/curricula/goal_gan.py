"""GoalGAN — a least-squares GAN that generates goals of intermediate difficulty (spec §7).

Every generated goal is run ``rollouts_per_goal`` times; its mean success labels it positive iff it
lies in the GOID band ``[goid_low, goid_high]``. After ``fit_rate`` labelled goals the GAN is
trained on them (if any is positive), so the generator drifts toward goals the learner solves
sometimes but not always. A share ``p_old`` of the contexts replays (noisy) goals from an archive of
already-mastered ones. Costs are ignored; the signal is the episode's success flag.

Networks work in the reference's normalised coordinates ``z = (c - center) / (ub - lb)``: the box
is ``[-0.5, 0.5]^d`` while the generator's tanh reaches ``[-1, 1]^d``, so generated goals can land
outside the box and are clipped. Fix of D10: they are clipped *before* they are queued and
matched, so every generated goal can be labelled.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any, Mapping

import flax.linen as nn
import jax
import jax.numpy as jnp
import numpy as np
import optax

from safe_curricula.config_util import check
from safe_curricula.curricula import nets
from safe_curricula.curricula.base import Curriculum, CurriculumTask, EpisodeResult
from safe_curricula.curricula.baseline_util import TASK_NAMES, PendingContexts, build_config
from safe_curricula.curricula.registry import register_builtin

#: Fixed noise used only to *display* the generator's current distribution in diagnostics.
DIAGNOSTIC_GOALS = 200


@dataclass(frozen=True)
class GoalGANConfig:
    """GoalGAN hyper-parameters (spec §7.4: identical in every environment)."""

    noise_level: float = 0.1
    fit_rate: int = 200
    p_old: float = 0.2
    rollouts_per_goal: int = 4
    goid_low: float = 0.25
    goid_high: float = 0.75
    archive_distance: float = 0.01
    generator_hidden: tuple[int, ...] = (256, 256)
    discriminator_hidden: tuple[int, ...] = (128, 128)
    pretrain_samples: int = 1000
    pretrain_iterations: int = 500
    train_iterations: int = 250
    batch_size: int = 64
    learning_rate: float = 1e-3

    def __post_init__(self) -> None:
        check(self.noise_level >= 0, "noise_level", "must be >= 0")
        check(self.fit_rate >= 1, "fit_rate", "must be >= 1")
        check(0.0 <= self.p_old <= 1.0, "p_old", "must be in [0, 1]")
        check(self.rollouts_per_goal >= 1, "rollouts_per_goal", "must be >= 1")
        check(0.0 <= self.goid_low <= self.goid_high <= 1.0, "goid_low", "must satisfy 0 <= goid_low <= goid_high <= 1")
        check(self.archive_distance >= 0, "archive_distance", "must be >= 0")
        check(min(self.generator_hidden + self.discriminator_hidden, default=0) >= 1, "generator_hidden",
              "and discriminator_hidden need positive widths")
        check(self.pretrain_samples >= 1, "pretrain_samples", "must be >= 1")
        check(self.pretrain_iterations >= 0, "pretrain_iterations", "must be >= 0")
        check(self.train_iterations >= 1, "train_iterations", "must be >= 1")
        check(self.batch_size >= 1, "batch_size", "must be >= 1")
        check(self.learning_rate > 0, "learning_rate", "must be > 0")


PRESETS: dict[str, dict[str, Any]] = {name: {} for name in TASK_NAMES}

_leaky_relu = functools.partial(nn.leaky_relu, negative_slope=0.1)


@dataclass(frozen=True)
class GANParts:
    """The static (hashable) pieces of the GAN: architectures and optimiser."""

    generator: nets.MLP
    discriminator: nets.MLP
    optimizer: optax.GradientTransformation


@functools.partial(jax.jit, static_argnames=("parts",))
def _train(parts: GANParts, state: dict[str, Any], real: jax.Array, labels: jax.Array, noise: jax.Array):
    """LSGAN outer iterations (one discriminator then one generator step each) via ``lax.scan``.

    ``real`` (I, B, d) / ``labels`` (I, B) are the labelled batches, ``noise`` (I, B, d) the generator
    inputs. Discriminator targets: ``2y - 1`` for real points, -1 for generated ones; the generator
    pushes D(G(noise)) toward 1 (spec §7.1).
    """

    def discriminate(disc_params: Any, x: jax.Array) -> jax.Array:
        return parts.discriminator.apply(disc_params, x)[:, 0]

    def iteration(carry: dict[str, Any], batch: tuple[jax.Array, jax.Array, jax.Array]):
        real_x, real_y, eta = batch
        fake = parts.generator.apply(carry["gen"], eta)
        inputs = jnp.concatenate([real_x, fake])
        targets = jnp.concatenate([2.0 * real_y - 1.0, -jnp.ones(len(eta))])
        disc_loss, disc_grads = jax.value_and_grad(
            lambda p: jnp.mean((targets - discriminate(p, inputs)) ** 2)
        )(carry["disc"])
        disc_updates, disc_opt = parts.optimizer.update(disc_grads, carry["disc_opt"], carry["disc"])
        disc = optax.apply_updates(carry["disc"], disc_updates)
        gen_loss, gen_grads = jax.value_and_grad(
            lambda p: jnp.mean((discriminate(disc, parts.generator.apply(p, eta)) - 1.0) ** 2)
        )(carry["gen"])
        gen_updates, gen_opt = parts.optimizer.update(gen_grads, carry["gen_opt"], carry["gen"])
        gen = optax.apply_updates(carry["gen"], gen_updates)
        new_carry = {"gen": gen, "disc": disc, "gen_opt": gen_opt, "disc_opt": disc_opt}
        return new_carry, jnp.stack([disc_loss, gen_loss])

    state, losses = jax.lax.scan(iteration, state, (real, labels, noise))
    return state, losses[-1]


@functools.partial(jax.jit, static_argnames=("generator",))
def _generate(generator: nets.MLP, params: Any, noise: jax.Array) -> jax.Array:
    return generator.apply(params, noise)


class GoalGANCurriculum(Curriculum):
    """GoalGAN with rollout queue, GOID labelling, success archive and periodic GAN training."""

    def __init__(self, task: CurriculumTask, seed: int, config: GoalGANConfig) -> None:
        super().__init__(task, seed)
        self.config = config
        bounds = task.space.bounds
        self.dim = bounds.dim
        self.center = (bounds.low_array + bounds.high_array) / 2
        self.scale = bounds.high_array - bounds.low_array
        self.noise_std = config.noise_level * self.scale
        self.parts = GANParts(
            generator=nets.MLP(config.generator_hidden, self.dim, nn.relu, output_activation=nn.tanh, xavier=True),
            discriminator=nets.MLP(config.discriminator_hidden, 1, _leaky_relu, xavier=True),
            optimizer=nets.torch_rmsprop(config.learning_rate),
        )
        self.gan = self._initial_gan()
        self.queue = np.zeros((0, self.dim))
        self.queue_ids = np.zeros(0, dtype=np.int64)
        self.handed_out = PendingContexts(self.dim)
        self.outcomes: dict[int, list[float]] = {}
        self.next_goal_id = 0
        self.labelled_contexts = np.zeros((0, self.dim))
        self.labels = np.zeros(0)
        self.archive = np.zeros((0, self.dim))
        self.fits = 0
        self.last_losses = (float("nan"), float("nan"))
        self._pretrain()

    def _initial_gan(self) -> dict[str, Any]:
        """Freshly initialised generator / discriminator parameters and their optimiser states."""
        gen = nets.init_params(self.parts.generator, self.rng, self.dim)
        disc = nets.init_params(self.parts.discriminator, self.rng, self.dim)
        optimizer = self.parts.optimizer
        return {"gen": gen, "disc": disc, "gen_opt": optimizer.init(gen), "disc_opt": optimizer.init(disc)}

    def _pretrain(self) -> None:
        """Pre-train on uniform contexts, all labelled positive, so the generator starts near uniform."""
        uniform = self.task.space.bounds.sample(self.rng, self.config.pretrain_samples)
        if self.config.pretrain_iterations > 0:
            self._train_gan(uniform, np.ones(len(uniform)), self.config.pretrain_iterations)

    def _train_gan(self, contexts: np.ndarray, labels: np.ndarray, iterations: int) -> None:
        """Real batches cycle through the labelled set in order with wrap-around (spec §7.1).

        Runs in chunks of ``train_iterations`` so pre-training (500) and training (250) share one
        compiled scan.
        """
        batch, chunk = self.config.batch_size, self.config.train_iterations
        rows = (np.arange(iterations)[:, None] * batch + np.arange(batch)) % len(contexts)
        real = ((contexts - self.center) / self.scale).astype(np.float32)[rows]
        real_labels = labels.astype(np.float32)[rows]
        noise = self.rng.standard_normal((iterations, batch, self.dim)).astype(np.float32)
        for start in range(0, iterations, chunk):
            part = slice(start, start + chunk)
            self.gan, losses = _train(self.parts, self.gan, real[part], real_labels[part], noise[part])
        self.last_losses = (float(losses[0]), float(losses[1]))

    def _generate_goal(self) -> np.ndarray:
        eta = self.rng.standard_normal((1, self.dim)).astype(np.float32)
        z = np.asarray(_generate(self.parts.generator, self.gan["gen"], eta), dtype=np.float64)[0]
        noisy = self.center + z * self.scale + self.rng.normal(0.0, self.noise_std)
        return self.task.space.bounds.clip(noisy)

    def sample(self, n: int) -> np.ndarray:
        return np.stack([self._sample_one() for _ in range(n)])

    def _sample_one(self) -> np.ndarray:
        """Queued rollout of a pending goal, else (p_old) a noisy archived goal, else a new goal."""
        if len(self.queue) == 0:
            if len(self.archive) > 0 and self.rng.random() <= self.config.p_old:
                base = self.archive[self.rng.integers(len(self.archive))]
                return self.task.space.bounds.clip(base + self.rng.normal(0.0, self.noise_std))
            goal = self._generate_goal()  # clipped before it is queued and matched (D10)
            goal_id = self.next_goal_id
            self.next_goal_id += 1
            self.outcomes[goal_id] = []
            copies = self.config.rollouts_per_goal
            self.queue = np.vstack([self.queue, np.tile(goal, (copies, 1))])
            self.queue_ids = np.append(self.queue_ids, np.full(copies, goal_id))
        context, goal_id = self.queue[0], self.queue_ids[0]
        self.queue, self.queue_ids = self.queue[1:], self.queue_ids[1:]
        self.handed_out.add(context, [goal_id])
        return context.copy()

    def observe(self, episode: EpisodeResult) -> None:
        goal_id = self.handed_out.pop(np.asarray(episode.context, np.float64))
        if goal_id is None:
            return  # an archive replay: its outcome is not used for labelling
        self.outcomes[goal_id].append(float(episode.success))
        if len(self.outcomes[goal_id]) >= self.config.rollouts_per_goal:
            self._label(np.asarray(episode.context, np.float64), float(np.mean(self.outcomes.pop(goal_id))))
        if len(self.labels) >= self.config.fit_rate:
            if self.labels.any():
                self._train_gan(self.labelled_contexts, self.labels, self.config.train_iterations)
                self.fits += 1
            self.labelled_contexts, self.labels = np.zeros((0, self.dim)), np.zeros(0)

    def _label(self, goal: np.ndarray, mean_success: float) -> None:
        """GOID label; mastered goals join the archive unless an archived goal is already close."""
        positive = self.config.goid_low <= mean_success <= self.config.goid_high
        self.labelled_contexts = np.vstack([self.labelled_contexts, goal])
        self.labels = np.append(self.labels, float(positive))
        if mean_success > self.config.goid_high:
            radius = self.config.archive_distance * np.linalg.norm(self.scale)
            if len(self.archive) == 0 or np.min(np.linalg.norm(self.archive - goal, axis=1)) > radius:
                self.archive = np.vstack([self.archive, goal])

    def generator_goals(self) -> np.ndarray:
        """Generator output on fixed noise, before exploration noise and clipping: a picture of the
        current goal distribution (may extend past the box, where proposals would be clipped)."""
        eta = np.random.default_rng(0).standard_normal((DIAGNOSTIC_GOALS, self.dim)).astype(np.float32)
        z = np.asarray(_generate(self.parts.generator, self.gan["gen"], eta), dtype=np.float64)
        return self.center + z * self.scale

    def state_dict(self) -> dict[str, Any]:
        ids = sorted(self.outcomes)
        return {
            **super().state_dict(),
            "gan": nets.to_plain(self.gan),
            "queue": self.queue.copy(),
            "queue_ids": self.queue_ids.copy(),
            "handed_out": self.handed_out.state_dict(),
            "outcome_ids": np.asarray(ids, dtype=np.int64),
            "outcomes": [list(self.outcomes[i]) for i in ids],
            "next_goal_id": self.next_goal_id,
            "labelled_contexts": self.labelled_contexts.copy(),
            "labels": self.labels.copy(),
            "archive": self.archive.copy(),
            "fits": self.fits,
            "last_losses": list(self.last_losses),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        super().load_state_dict(state)
        self.gan = nets.from_plain(self.gan, state["gan"])
        self.queue = np.array(state["queue"], dtype=np.float64).reshape(-1, self.dim)
        self.queue_ids = np.array(state["queue_ids"], dtype=np.int64).reshape(-1)
        self.handed_out.load_state_dict(state["handed_out"])
        ids = np.asarray(state["outcome_ids"], dtype=np.int64).reshape(-1)
        self.outcomes = {int(i): [float(v) for v in values] for i, values in zip(ids, state["outcomes"])}
        self.next_goal_id = int(state["next_goal_id"])
        self.labelled_contexts = np.array(state["labelled_contexts"], dtype=np.float64).reshape(-1, self.dim)
        self.labels = np.array(state["labels"], dtype=np.float64).reshape(-1)
        self.archive = np.array(state["archive"], dtype=np.float64).reshape(-1, self.dim)
        self.fits = int(state["fits"])
        self.last_losses = (float(state["last_losses"][0]), float(state["last_losses"][1]))

    def diagnostics(self) -> dict[str, Any]:
        return {
            "fits": self.fits,
            "labelled": len(self.labels),
            "positive_share": float(self.labels.mean()) if len(self.labels) else float("nan"),
            "archive_size": len(self.archive),
            "queued": len(self.queue),
            "discriminator_loss": self.last_losses[0],
            "generator_loss": self.last_losses[1],
            "generator_goals": self.generator_goals(),
        }


@register_builtin("goal_gan")
def _build(task: CurriculumTask, seed: int, params: Mapping[str, Any]) -> GoalGANCurriculum:
    return GoalGANCurriculum(task, seed, build_config(GoalGANConfig, PRESETS, task, params))
