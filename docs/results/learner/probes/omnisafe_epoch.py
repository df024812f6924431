"""One PPOLag epoch of ours and of OmniSafe 0.5.0 side by side, from the same batch and the same weights.

One-off probe behind a finding of its README, kept to reproduce it; not a diagnostic (those are
``safe_curricula.analysis``'s, e.g. ``safe-curricula diagnose``), so it may break when internals move.

The learner issue's open question: OmniSafe's single-env PPOLag solved Goal seed 1, and our revision 1
with a single env did not. This probe removes every source of randomness but the code: both learners
start from the same weights (ours, copied into OmniSafe's torch modules), read the same epoch of
transitions (synthetic, with episodes that end by success, by time-out and by the epoch's cut), and
update with full-batch minibatches, so that neither shuffles. It then compares, after each of a few
epochs on the same batch (J_c changing between them): lambda, the number of passes before the KL
stop, the final KL and every weight of actor, reward critic and cost critic.

It exercises everything from GAE and advantage processing to the lambda step, the lr decay, the
clipped surrogate, the critics' L2, gradient clipping and the KL early stop. It does not cover the
rollout (acting, bootstrapping at episode ends), which it feeds with the same values on both sides.

Run in the OmniSafe probe venv (``../omnisafe/setup.sh``), from the repo root:

    .venv-omnisafe/bin/python docs/results/learner/probes/omnisafe_epoch.py
    .venv-omnisafe/bin/python docs/results/learner/probes/omnisafe_epoch.py --minibatch 64   # shuffled: statistics only

Exit status 1 if any compared quantity differs by more than ``--tolerance`` (relative to the
weight's scale) with full-batch updates.
"""

from __future__ import annotations

import argparse
import os
import sys
import types

os.environ.setdefault("JAX_PLATFORMS", "cpu")
sys.modules.setdefault("safety_gymnasium", types.ModuleType("safety_gymnasium"))  # see run_omnisafe.py

import gymnasium  # noqa: E402
import jax  # noqa: E402
import jax.numpy as jnp  # noqa: E402
import numpy as np  # noqa: E402
import torch  # noqa: E402
from omnisafe.algorithms.on_policy.naive_lagrange.ppo_lag import PPOLag  # noqa: E402
from omnisafe.common.buffer import VectorOnPolicyBuffer  # noqa: E402
from omnisafe.common.lagrange import Lagrange  # noqa: E402
from omnisafe.models.actor_critic.constraint_actor_critic import ConstraintActorCritic  # noqa: E402
from omnisafe.utils.config import Config  # noqa: E402

from safe_curricula.learners.networks import gaussian_log_prob  # noqa: E402
from safe_curricula.learners.ppo_lag import PPOLagConfig, PPOLagrangian  # noqa: E402
from safe_curricula.learners.rollout import RolloutBuffer, successor_values  # noqa: E402

GAMMA, LAM = 0.99, 0.95
HORIZON = 1000


class QuietLogger:
    """What PPOLag's update asks of OmniSafe's logger: J_c from the episode-cost window, and storage."""

    def __init__(self) -> None:
        self.jc = 0.0
        self.stored: dict[str, object] = {}

    def get_stats(self, key: str) -> list[float]:
        assert key == "Metrics/EpCost", key
        return [self.jc]

    def store(self, data: dict[str, object]) -> None:
        self.stored.update(data)

    def log(self, msg: str) -> None:
        self.stored["log"] = msg


def synthetic_epoch(learner: PPOLagrangian, params: jnp.ndarray, steps: int, obs_dim: int, seed: int):
    """Transitions as our rollout stores them (already-normalised obs), with their episode ends.

    Returns the per-step arrays and a list of (end index, kind, bootstrap values) for the ends.
    """
    rng = np.random.default_rng(seed)
    obs = np.clip(rng.normal(size=(steps, obs_dim)), -5, 5).astype(np.float32)
    mean, log_std = learner._actor(params, jnp.asarray(obs))
    actions = np.asarray(mean + jnp.exp(log_std) * rng.normal(size=mean.shape).astype(np.float32))
    log_probs = np.asarray(gaussian_log_prob(mean, log_std, jnp.asarray(actions)))
    values_r, values_c = (np.asarray(v) for v in learner._critics(params, jnp.asarray(obs)))
    rewards = (0.05 * rng.normal(size=steps)).astype(np.float32)
    costs = (rng.random(steps) < 0.08).astype(np.float32)
    ends: list[tuple[int, str]] = []
    start = 0
    while start < steps:  # episodes: success after a random time, else the time-out
        length = int(rng.integers(150, HORIZON + 1)) if rng.random() < 0.5 else HORIZON
        end = start + length - 1
        if end >= steps:
            ends.append((steps - 1, "cut"))
            break
        kind = "success" if length < HORIZON else "timeout"
        if kind == "success":
            rewards[end] += 10.0
        ends.append((end, kind))
        start = end + 1
    extra_obs = np.clip(rng.normal(size=(len(ends), obs_dim)), -5, 5).astype(np.float32)  # final / next obs
    extra_r, extra_c = (np.asarray(v) for v in learner._critics(params, jnp.asarray(extra_obs)))
    boot = [(end, kind, float(extra_r[i]), float(extra_c[i])) for i, (end, kind) in enumerate(ends)]
    return dict(obs=obs, actions=actions, log_probs=log_probs, values_r=values_r, values_c=values_c,
                rewards=rewards, costs=costs), boot


def our_rollout(data: dict, boot: list, steps: int, obs_dim: int, act_dim: int) -> RolloutBuffer:
    buf = RolloutBuffer.allocate(steps, 1, obs_dim, act_dim)
    buf.obs[:, 0], buf.actions[:, 0], buf.log_probs[:, 0] = data["obs"], data["actions"], data["log_probs"]
    buf.rewards[:, 0], buf.costs[:, 0] = data["rewards"], data["costs"]
    buf.reward_values[:, 0], buf.cost_values[:, 0] = data["values_r"], data["values_c"]
    episode_ends = np.zeros((steps, 1), bool)
    terminated = np.zeros((steps, 1), bool)
    final_r, final_c = np.zeros((steps, 1), np.float32), np.zeros((steps, 1), np.float32)
    last_r, last_c = np.zeros(1, np.float32), np.zeros(1, np.float32)
    for end, kind, vr, vc in boot:
        if kind == "cut":  # the epoch cuts a running episode: bootstrap from the next observation
            last_r[:], last_c[:] = vr, vc
            continue
        episode_ends[end, 0] = True
        terminated[end, 0] = kind == "success"
        final_r[end, 0], final_c[end, 0] = vr, vc
    buf.episode_ends[:] = episode_ends
    buf.next_reward_value[:] = successor_values(buf.reward_values, last_r, final_r, episode_ends, terminated)
    buf.next_cost_value[:] = successor_values(buf.cost_values, last_c, final_c, episode_ends, terminated)
    return buf


def omnisafe_algo(cfg: PPOLagConfig, obs_dim: int, act_dim: int, epochs: int, steps: int) -> PPOLag:
    """OmniSafe's PPOLag object with only what ``_update`` reads: config, actor-critic, buffer, logger, lambda."""
    net = {"hidden_sizes": list(cfg.hidden_sizes), "activation": cfg.activation, "lr": cfg.actor_lr}
    model_cfgs = Config.dict2config({
        "weight_initialization_mode": "kaiming_uniform", "actor_type": "gaussian_learning",
        "linear_lr_decay": cfg.actor_lr_decay, "exploration_noise_anneal": False, "std_range": [0.5, 0.1],
        "actor": dict(net), "critic": {**net, "lr": cfg.critic_lr},
    })
    algo_cfgs = Config.dict2config({
        "batch_size": cfg.minibatch_size, "update_iters": cfg.update_iters, "kl_early_stop": cfg.kl_early_stop,
        "target_kl": cfg.target_kl, "use_cost": True, "use_critic_norm": True, "critic_norm_coef": cfg.critic_l2,
        "use_max_grad_norm": True, "max_grad_norm": cfg.max_grad_norm, "clip": cfg.clip_ratio,
        "entropy_coef": cfg.entropy_coef,
    })
    obs_space = gymnasium.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
    act_space = gymnasium.spaces.Box(-1.0, 1.0, (act_dim,), np.float32)
    algo = PPOLag.__new__(PPOLag)
    algo._cfgs = Config.dict2config({"algo_cfgs": algo_cfgs.todict(), "model_cfgs": model_cfgs.todict()})
    algo._actor_critic = ConstraintActorCritic(obs_space, act_space, model_cfgs, epochs)
    algo._buf = VectorOnPolicyBuffer(obs_space, act_space, steps, cfg.gamma, cfg.gae_lambda, cfg.gae_lambda,
                                     "gae", 0.0, True, True, num_envs=1)
    algo._logger = QuietLogger()
    algo._lagrange = Lagrange(cost_limit=cfg.cost_limit, lagrangian_multiplier_init=cfg.lagrange_init,
                              lambda_lr=cfg.lagrange_lr, lambda_optimizer="Adam")
    return algo


def linears(module: torch.nn.Module) -> list[torch.nn.Linear]:
    return [m for m in module.modules() if isinstance(m, torch.nn.Linear)]


def flax_dense_layers(tree: dict) -> list[dict]:
    mlp = tree["params"]["MLP_0"]
    return [mlp[f"Dense_{i}"] for i in range(len(mlp))]


def networks(learner: PPOLagrangian, params: jnp.ndarray, algo: PPOLag) -> dict[str, tuple[dict, torch.nn.Module]]:
    """Each network as (our parameter tree, OmniSafe's module holding its linear layers)."""
    actor_flat, reward_flat, cost_flat = learner._split(params)
    return {"actor": (learner._unravel_actor(actor_flat), algo._actor_critic.actor.mean),
            "reward critic": (learner._unravel_critic(reward_flat), algo._actor_critic.reward_critic),
            "cost critic": (learner._unravel_critic(cost_flat), algo._actor_critic.cost_critic)}


def layer_pairs(tree: dict, module: torch.nn.Module) -> list[tuple[dict, torch.nn.Linear]]:
    return list(zip(flax_dense_layers(tree), linears(module), strict=True))


def copy_weights(learner: PPOLagrangian, params: jnp.ndarray, algo: PPOLag) -> None:
    nets = networks(learner, params, algo)
    with torch.no_grad():
        for tree, module in nets.values():
            for dense, linear in layer_pairs(tree, module):
                linear.weight.copy_(torch.from_numpy(np.array(dense["kernel"]).T))
                linear.bias.copy_(torch.from_numpy(np.array(dense["bias"])))
        log_std = nets["actor"][0]["params"]["log_std"]
        algo._actor_critic.actor.log_std.copy_(torch.from_numpy(np.array(log_std)))


def fill_omnisafe_buffer(algo: PPOLag, data: dict, boot: list) -> None:
    t = lambda x: torch.as_tensor(np.asarray(x, dtype=np.float32))  # noqa: E731
    ends = {end: (kind, vr, vc) for end, kind, vr, vc in boot}
    for i in range(len(data["obs"])):
        algo._buf.store(obs=t(data["obs"][i : i + 1]), act=t(data["actions"][i : i + 1]), reward=t(data["rewards"][i : i + 1]),
                        cost=t(data["costs"][i : i + 1]), value_r=t(data["values_r"][i : i + 1]),
                        value_c=t(data["values_c"][i : i + 1]), logp=t(data["log_probs"][i : i + 1]))
        if i in ends:
            kind, vr, vc = ends[i]
            last_r, last_c = (torch.zeros(1), torch.zeros(1)) if kind == "success" else (t([vr]), t([vc]))
            algo._buf.finish_path(last_r, last_c, idx=0)


def compare(learner: PPOLagrangian, params: jnp.ndarray, algo: PPOLag) -> dict[str, float]:
    """Largest difference per network, relative to the largest weight of that network."""
    out = {}
    nets = networks(learner, params, algo)
    for name, (tree, module) in nets.items():
        diffs, scale = [], 0.0
        for dense, linear in layer_pairs(tree, module):
            for ours, theirs in ((np.asarray(dense["kernel"]).T, linear.weight), (np.asarray(dense["bias"]), linear.bias)):
                theirs = theirs.detach().numpy()
                diffs.append(np.abs(ours - theirs).max())
                scale = max(scale, np.abs(theirs).max())
        out[name] = float(max(diffs) / scale)
    ours_log_std = np.asarray(nets["actor"][0]["params"]["log_std"])
    out["log_std"] = float(np.abs(ours_log_std - algo._actor_critic.actor.log_std.detach().numpy()).max())
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--steps", type=int, default=5000, help="steps in the epoch (Goal: 5000)")
    parser.add_argument("--epochs", type=int, default=4, help="consecutive updates on the same batch")
    parser.add_argument("--minibatch", type=int, default=0, help="minibatch size; 0 = the whole epoch (no shuffle)")
    parser.add_argument("--obs-dim", type=int, default=75, help="Safety-Goal's observation size with its context")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--target-kl", type=float, default=0.02, help="lower it (e.g. 0.003) to exercise the KL stop")
    parser.add_argument("--tolerance", type=float, default=1e-4)
    args = parser.parse_args(argv)
    torch.manual_seed(args.seed)
    torch.set_num_threads(1)
    act_dim, total_epochs = 2, 300
    cfg = PPOLagConfig(steps_per_epoch=args.steps, update_iters=15, minibatch_size=args.minibatch or args.steps,
                       target_kl=args.target_kl)
    learner = PPOLagrangian(cfg, args.obs_dim, act_dim, total_epochs)
    state = learner.init(jax.random.PRNGKey(args.seed))
    data, boot = synthetic_epoch(learner, state.params, args.steps, args.obs_dim, args.seed)
    print(f"epoch of {args.steps} steps: ends {[(e, k) for e, k, *_ in boot]}")
    algo = omnisafe_algo(cfg, args.obs_dim, act_dim, total_epochs, args.steps)
    copy_weights(learner, state.params, algo)
    print("initial weights:", compare(learner, state.params, algo))
    worst = 0.0
    for epoch, jc in enumerate([12.0, 30.0, 4.0, 0.0][: args.epochs]):
        fill_omnisafe_buffer(algo, data, boot)
        algo._logger.jc = jc
        algo._update()
        algo._actor_critic.actor_scheduler.step()
        state, metrics = learner.update(state, our_rollout(data, boot, args.steps, args.obs_dim, act_dim),
                                        [jc] * cfg.cost_window)  # a full window of J_c, as OmniSafe's logger mean
        theirs = algo._logger.stored
        diffs = compare(learner, state.params, algo)
        lam_ours, lam_theirs = metrics["lagrange_multiplier"], algo._lagrange.lagrangian_multiplier.item()
        print(f"epoch {epoch} (J_c {jc}): lambda {lam_ours:.6f} / {lam_theirs:.6f}; passes {metrics['update_passes']:.0f} / "
              f"{theirs['Train/StopIter']}; KL {metrics['kl']:.6f} / {theirs['Train/KL']:.6f}; "
              f"weights max rel diff {', '.join(f'{k} {v:.1e}' for k, v in diffs.items())}")
        worst = max(worst, *diffs.values(), abs(lam_ours - lam_theirs))
        if not args.minibatch and metrics["update_passes"] != theirs["Train/StopIter"]:
            worst = float("inf")
    print(f"largest difference: {worst:.2e} (tolerance {args.tolerance:g})")
    return 0 if args.minibatch or worst <= args.tolerance else 1


if __name__ == "__main__":
    sys.exit(main())
