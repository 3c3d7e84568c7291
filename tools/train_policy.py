"""Train a policy on ``odin_sim/StationKeeping-v0`` with SAC and export its weights (issue 21).

Usage::

    python tools/train_policy.py [--out examples/learned_policy.npz] [--seed 0]
        [--timesteps 150000] [--budget-min 40] [--eval-episodes 20]

Install first (optional extra ``[rl]``: stable-baselines3 and torch, not in the default or the
test install). PyPI's Linux torch wheel pulls the CUDA libraries (torch 2.13.0: 29 wheels,
2.74 GB to download, measured from PyPI's file sizes); the CPU wheel is 0.19 GB::

    pip install torch --index-url https://download.pytorch.org/whl/cpu
    pip install '.[rl]'

What it does, printed as it goes:

1. The environment: ``StationKeeping-v0`` with :data:`ENV_OPTIONS` (agent period 0.05 s on
   the 1 ms physics; start up to 2.5 m from the point, so that the policy also learns the
   approach the paper's case (a) begins with; a constant current of 0-0.15 m/s in any
   direction; 30 s episodes). Reward per agent step: −1 [1/m] · (distance beyond the
   region, 0.2 m sphere) − 1 · (Σ_k (u_k/u_max)² / 8, the realized thrusts' quadratic power
   model): energy-aware.
2. The policy's input (:class:`PolicyInput`): the environment's 18 observations minus the
   world position and v_d (so the policy depends on the error, not on where the point is,
   and is not fed an input it never saw vary), each scaled by :data:`INPUT_SCALE`.
3. SAC (stable-baselines3), actor and critics of two hidden layers of 64 ReLU units, seeded
   (``--seed``: torch, numpy, the environment), one torch thread. Why SAC rather than PPO:
   the action is continuous and bounded, and SAC's deterministic action tanh(μ) is bounded by
   construction (the exported network ends in tanh, nothing is clipped); and each sample
   costs 50 physics steps, which SAC's replay reuses (off-policy) where PPO discards them
   after a few epochs. The cost is the gradient step per sample (≈ 100-150 samples/s on one
   busy core, measured), hence the budget below.
4. The budget: ``--timesteps`` agent steps, stopped early (and said so) if the wall time
   passes ``--budget-min`` minutes; at most 1 h on the 2-core machine.
5. The export (:func:`export`): the actor's layer matrices, the input selection and scale,
   τ_max and the agent period into one ``.npz`` (the format ``examples/learned_policy.py``
   reads; written atomically), checked against stable-baselines3's own deterministic action
   on the evaluation episodes' observations.
6. The evaluation: ``--eval-episodes`` episodes of the exported weights (numpy, as the
   plug-in runs them) on seeds 10 000 + i, printing the mean return and the episode metrics.

SIGINT/SIGTERM stop the training without writing a file (exit 130/143).
"""

from __future__ import annotations

import argparse
import importlib.util
import json
import signal
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import odin_sim.envs  # noqa: F401  (registers the environments)
from odin_sim.common.atomic import atomic_path

ROOT = Path(__file__).resolve().parents[1]
ENV_ID = "odin_sim/StationKeeping-v0"
ENV_OPTIONS: dict[str, object] = {
    "control_period_s": 0.05,
    "duration_s": 30.0,
    "initial_offset_m": 2.5,
    "max_current_mps": 0.15,
    "current_direction": "sphere",
    "reward_error": "region",
    "reward_effort": "power",
    "error_weight": 1.0,
    "effort_weight": 1.0,
    "max_error_m": 6.0,
}
"""The training environment's options (module docstring, item 1)."""
INPUT_INDEX = np.arange(3, 15)
"""Observation entries the policy reads: attitude (3), ν (6), Rᵀ(p_d − p) (3)."""
INPUT_SCALE = np.array([2.0] * 3 + [2.0] * 3 + [2.0] * 3 + [1.0] * 3)
"""Their scales: 1/(0.5 rad), 1/(0.5 m/s), 1/(0.5 rad/s), 1/(1 m)."""
HIDDEN = [64, 64]
"""Hidden layer widths of actor and critics [-]."""
EVAL_SEED = 10_000
"""First seed of the evaluation episodes (never used in training, which draws from --seed)."""


def _load_plugin():
    path = ROOT / "examples" / "learned_policy.py"
    spec = importlib.util.spec_from_file_location("odin_sim_learned_policy", path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


PLUGIN = _load_plugin()


class PolicyInput(gym.ObservationWrapper):
    """The policy's input: ``observation[INPUT_INDEX] * INPUT_SCALE`` (float32 for torch)."""

    def __init__(self, env: gym.Env) -> None:
        super().__init__(env)
        n = INPUT_INDEX.shape[0]
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (n,), dtype=np.float32)

    def observation(self, observation: np.ndarray) -> np.ndarray:
        return (observation[INPUT_INDEX] * INPUT_SCALE).astype(np.float32)


def make_env() -> gym.Env:
    return gym.make(ENV_ID, **ENV_OPTIONS)


class Progress:
    """Stable-baselines3 callback: a line every ``every`` steps; stop past the wall budget."""

    def __init__(self, budget_s: float, every: int) -> None:
        from stable_baselines3.common.callbacks import BaseCallback

        outer = self

        class _Callback(BaseCallback):
            def _on_step(self) -> bool:
                return outer.on_step(self)

        self.callback = _Callback()
        self.budget_s = budget_s
        self.every = every
        self.start = time.perf_counter()
        self.returns: list[float] = []
        self.episode_return = 0.0
        self.stopped_by_budget = False

    def on_step(self, callback) -> bool:
        self.episode_return += float(callback.locals["rewards"][0])
        if callback.locals["dones"][0]:
            self.returns.append(self.episode_return)
            self.episode_return = 0.0
        steps = callback.num_timesteps
        elapsed = time.perf_counter() - self.start
        if steps % self.every == 0:
            recent = self.returns[-10:]
            mean = f"{np.mean(recent):9.2f}" if recent else "      n/a"
            print(
                f"  {steps:7d} steps  {elapsed / 60:5.1f} min  {steps / elapsed:6.1f} steps/s  "
                f"episodes {len(self.returns):4d}  mean return of the last 10 {mean}",
                flush=True,
            )
        if elapsed > self.budget_s:
            self.stopped_by_budget = True
            print(f"  wall budget of {self.budget_s / 60:.0f} min reached at {steps} steps")
            return False
        return True


def export(model, path: Path, training: dict) -> None:
    """The actor's deterministic network into ``path`` (format of examples/learned_policy.py)."""
    import torch

    linears = [m for m in model.actor.latent_pi if isinstance(m, torch.nn.Linear)]
    linears.append(model.actor.mu)
    arrays: dict[str, np.ndarray] = {
        "format_version": np.array(PLUGIN.FORMAT_VERSION),
        "n_layers": np.array(len(linears)),
        "hidden_activation": np.array("relu"),
        "reward_error": np.array(ENV_OPTIONS["reward_error"]),
        "observation_index": INPUT_INDEX.astype(np.int64),
        "observation_scale": INPUT_SCALE.astype(np.float64),
        "wrench_limit": np.asarray(training["wrench_limit"], dtype=np.float64),
        "period_s": np.array(float(ENV_OPTIONS["control_period_s"])),
        "training": np.array(json.dumps(training, sort_keys=True)),
    }
    for i, layer in enumerate(linears):
        arrays[f"layer{i}_weight"] = layer.weight.detach().double().numpy()
        arrays[f"layer{i}_bias"] = layer.bias.detach().double().numpy()
    with atomic_path(path) as temporary, open(temporary, "wb") as handle:
        np.savez_compressed(handle, **arrays)


def evaluate(weights, episodes: int, model=None) -> dict:
    """Mean return and episode metrics of ``weights`` (numpy) over ``episodes`` seeded
    episodes; with ``model``, the largest difference to its own deterministic action."""
    env = make_env()
    returns, metrics, largest = [], [], 0.0
    for i in range(episodes):
        observation, _ = env.reset(seed=EVAL_SEED + i)
        total, done = 0.0, False
        while not done:
            action = PLUGIN.policy_action(weights, observation)
            if model is not None:
                theirs, _ = model.predict(
                    (observation[INPUT_INDEX] * INPUT_SCALE).astype(np.float32), deterministic=True
                )
                largest = max(largest, float(np.max(np.abs(theirs - action))))
            observation, reward, terminated, truncated, info = env.step(action)
            total += reward
            done = terminated or truncated
        returns.append(total)
        metrics.append(info["metrics"])
    env.close()
    whole = [m["whole_run"] for m in metrics]
    return {
        "episodes": episodes,
        "mean_return": float(np.mean(returns)),
        "min_return": float(np.min(returns)),
        "max_excess_m_median": float(np.median([m["max_excess_m"] for m in whole])),
        "thruster_effort_sq_median": float(np.median([m["thruster_effort_sq"] for m in whole])),
        "largest_action_difference_to_sb3": largest,
    }


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=ROOT / "examples" / "learned_policy.npz")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timesteps", type=int, default=150_000, help="agent steps [-]")
    parser.add_argument("--budget-min", type=float, default=40.0, help="wall budget [min]")
    parser.add_argument("--eval-episodes", type=int, default=20)
    args = parser.parse_args(argv)
    if not 0 < args.budget_min <= 60:
        parser.error("--budget-min: expected minutes in (0, 60]")

    import torch
    from stable_baselines3 import SAC

    def stop(signum: int, frame: object) -> None:
        raise KeyboardInterrupt

    signal.signal(signal.SIGTERM, stop)
    torch.set_num_threads(1)
    env = PolicyInput(make_env())
    wrench_limit = env.unwrapped.wrench_max.tolist()
    print(f"environment {ENV_ID}: {json.dumps(ENV_OPTIONS)}")
    print(f"  τ_max = {np.round(wrench_limit, 2).tolist()} [N, N m]; input: observation "
          f"{INPUT_INDEX.tolist()} × {INPUT_SCALE.tolist()}")  # fmt: skip
    print(f"SAC, MLP {HIDDEN} ReLU, seed {args.seed}, {args.timesteps} steps, budget "
          f"{args.budget_min:.0f} min, torch {torch.__version__} on 1 thread")  # fmt: skip
    model = SAC(
        "MlpPolicy",
        env,
        policy_kwargs={"net_arch": HIDDEN},
        learning_starts=2_000,
        buffer_size=args.timesteps,
        batch_size=256,
        gamma=0.99,
        seed=args.seed,
        device="cpu",
        verbose=0,
    )
    progress = Progress(60.0 * args.budget_min, every=5_000)
    try:
        model.learn(args.timesteps, callback=progress.callback)
    except KeyboardInterrupt:
        print("interrupted: no weights written", file=sys.stderr)
        return 130
    train_s = time.perf_counter() - progress.start
    steps = int(model.num_timesteps)
    print(f"trained {steps} steps in {train_s / 60:.1f} min ({steps / train_s:.0f} steps/s)")
    training = {
        "algorithm": "SAC",
        "library": "stable-baselines3",
        "seed": args.seed,
        "timesteps": steps,
        "train_wall_s": round(train_s, 1),
        "stopped_by_budget": progress.stopped_by_budget,
        "env_id": ENV_ID,
        "env_options": ENV_OPTIONS,
        "hidden": HIDDEN,
        "wrench_limit": wrench_limit,
        "last_10_training_returns": [round(r, 3) for r in progress.returns[-10:]],
    }
    staging = args.out.with_name(args.out.stem + ".unchecked.npz")
    export(model, staging, training)
    weights = PLUGIN.load_weights(staging)
    print(f"evaluating the exported weights on {args.eval_episodes} episodes (seeds "
          f"{EVAL_SEED}…) with numpy")  # fmt: skip
    result = evaluate(weights, args.eval_episodes, model)
    print(json.dumps(result, indent=2))
    if result["largest_action_difference_to_sb3"] > 1e-4:
        print("the export does not reproduce the actor: no weights written", file=sys.stderr)
        staging.unlink()
        return 1
    training["evaluation"] = result
    export(model, args.out, training)
    staging.unlink()
    print(f"wrote {args.out} ({args.out.stat().st_size} bytes)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
