"""Train Shoot-v0 with Stable-Baselines3 PPO through a curriculum of starts, then score the
trained policy against the team's scripted ``shoot`` behaviour from the same starts.

Needs the ``rl`` extra (``pip install -e '.[rl]'``: Stable-Baselines3 and torch)::

    OMP_NUM_THREADS=1 python examples/train_shoot.py --steps 120000 --envs 2 --max-minutes 56 \
        --out out/train_shoot

What it does:

- **Curriculum** (``--curriculum spot,near,far``): each episode's start kind is drawn from a
  mix that moves on from ``"spot"`` (the robot just behind the ball, facing the goal) to
  ``"near"`` (the ball 0.4-0.7 m away, any direction) to ``"far"`` (anywhere) when the rollouts
  of the current kind score often enough (``--advance``), or when its share of the steps is
  spent; a quarter of the episodes keep drawing the earlier kinds. Each kind has its own time
  limit (``--limits``, s: 3, 6, 10; the scripted striker scores from ``"spot"`` within 2.5 s).
  From ``"far"`` starts a random policy never touches the ball in 10 s.
- **A decision every** ``--repeat`` **control cycles** (3: 10 Hz), the rewards of the cycles
  summed: a random action held 0.1 s moves the robot, and ``--gamma`` 0.99 spans 10 s.
- **Observations and rewards normalized** (``VecNormalize``), the goal's +-1 and the
  shaping (``--ball-to-goal``, ``--robot-to-ball``: reward per metre) scaled together.
- **The environment**: truth observations, ``stack="truth"`` (perception from the simulator:
  about twice the steps per second; the stations, the keeper's behaviour, the controllers,
  the physics and the referee run as in the full stack), the realistic world.
- **Checkpoints as it goes**: every ``--save-every`` steps ``ppo_shoot.zip`` (the policy),
  ``vecnormalize.pkl`` (the observation statistics), ``curve.json`` and
  ``learning_curve.png`` (per rollout: the success rate and the mean return of its episodes,
  per start kind, and the curriculum's stage).
- **Evaluation** (``--episodes`` starts of ``--eval-start``, seeds 10000 on): the
  deterministic policy, then the team's scripted striker from the same starts, against the
  same keeper: the learner's robot played by its stack (its station assigns it the attacker's
  role, its Behaviour Engine runs ``shoot``; ``ShootEnv.step_scripted``). ``result.json``
  holds both success rates with their counts. ``--evaluate DIR`` scores a saved checkpoint
  without training.
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
from pathlib import Path

import numpy as np

KINDS = ("spot", "near", "far")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--steps", type=int, default=120_000, help="PPO decisions (each --repeat cycles)"
    )
    ap.add_argument("--envs", type=int, default=2, help="environments in parallel")
    ap.add_argument("--obs", default="truth", choices=("truth", "belief"))
    ap.add_argument("--stack", default="truth", choices=("truth", "full"))
    ap.add_argument("--realism", default="realistic")
    ap.add_argument(
        "--curriculum", default="spot,near,far", help="start kinds in order (comma separated)"
    )
    ap.add_argument(
        "--limits", default="3,6,10", help="episode time limit per curriculum stage (s)"
    )
    ap.add_argument(
        "--advance",
        default="0.4,0.4",
        help="success rate of a kind's last 50 episodes that moves the curriculum on",
    )
    ap.add_argument(
        "--stage-share",
        default="0.15,0.2",
        help="share of --steps after which each stage moves on regardless",
    )
    ap.add_argument("--repeat", type=int, default=3, help="control cycles an action holds")
    ap.add_argument("--ball-to-goal", type=float, default=0.1, help="shaping (reward per m)")
    ap.add_argument("--robot-to-ball", type=float, default=0.05, help="shaping (reward per m)")
    ap.add_argument("--n-steps", type=int, default=512, help="PPO rollout per environment")
    ap.add_argument("--batch", type=int, default=128)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--gamma", type=float, default=0.99)
    ap.add_argument("--ent", type=float, default=0.0, help="entropy coefficient")
    ap.add_argument("--net", default="128,128", help="hidden layers of policy and value nets")
    ap.add_argument("--episodes", type=int, default=50, help="evaluation episodes")
    ap.add_argument("--eval-start", default="far", choices=KINDS)
    ap.add_argument("--save-every", type=int, default=8192, help="checkpoint period (steps)")
    ap.add_argument("--max-minutes", type=float, help="stop training after this wall time")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("out/train_shoot"))
    ap.add_argument("--evaluate", type=Path, help="only score the checkpoint in this directory")
    args = ap.parse_args()
    env_kwargs = {
        "obs": args.obs,
        "stack": args.stack,
        "realism": args.realism,
        "ball_to_goal_weight": args.ball_to_goal,
        "robot_to_ball_weight": args.robot_to_ball,
    }
    if args.evaluate is not None:
        result = evaluate(args.evaluate, env_kwargs, args.eval_start, args.episodes, args.repeat)
        (args.evaluate / "result.json").write_text(json.dumps(result, indent=2))
        print(json.dumps(result))
        return
    train(args, env_kwargs)


def make_curriculum_env():
    """The class of the training environment (defined in a function so that the
    environments' subprocesses import gymnasium only there)."""
    import gymnasium as gym

    from omnisoccer.envs import ShootEnv

    class StartMix(gym.Env):
        """Shoot-v0 whose start kind is drawn per episode from ``weights`` over ``kinds``:
        one ``ShootEnv`` per kind, each with its own time limit (``limits``, s), an action
        held for ``repeat`` control cycles (30 Hz) and their rewards summed;
        ``info["start"]`` names the episode's kind."""

        def __init__(self, kinds, limits, seed: int, repeat: int, **kwargs) -> None:
            self.kinds = list(kinds)
            self.envs = [
                ShootEnv(start=k, time_limit_s=t, **kwargs)
                for k, t in zip(kinds, limits, strict=True)
            ]
            self.observation_space = self.envs[0].observation_space
            self.action_space = self.envs[0].action_space
            self.weights = np.eye(len(kinds))[0]
            self.rng = np.random.default_rng(seed)
            self.repeat = repeat
            self.k = 0

        def set_weights(self, weights) -> None:
            self.weights = np.asarray(weights, float) / np.sum(weights)

        def reset(self, *, seed=None, options=None):
            self.k = int(self.rng.choice(len(self.kinds), p=self.weights))
            obs, info = self.envs[self.k].reset(seed=seed)
            info["start"] = self.kinds[self.k]
            return obs, info

        def step(self, action):
            total = 0.0
            for _ in range(self.repeat):
                obs, r, term, trunc, info = self.envs[self.k].step(action)
                total += r
                if term or trunc:
                    break
            info["start"] = self.kinds[self.k]
            return obs, total, term, trunc, info

    return StartMix


def stage_weights(stage: int, n: int) -> list[float]:
    """Start-kind weights at curriculum ``stage``: three quarters the stage's kind, the rest
    spread over the earlier ones."""
    w = np.zeros(n)
    w[stage] = 1.0 if stage == 0 else 0.75
    if stage:
        w[:stage] = 0.25 / stage
    return w.tolist()


def train(args, env_kwargs: dict) -> None:
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor
    from stable_baselines3.common.vec_env import SubprocVecEnv, VecNormalize

    torch.set_num_threads(1)
    kinds = args.curriculum.split(",")
    advance = [float(x) for x in args.advance.split(",")]
    limits = [float(x) for x in args.limits.split(",")]
    shares = np.cumsum([float(x) for x in args.stage_share.split(",")])
    out: Path = args.out
    out.mkdir(parents=True, exist_ok=True)

    def factory(rank: int):
        def make():
            env = make_curriculum_env()(
                kinds, limits, args.seed * 1000 + rank, args.repeat, **env_kwargs
            )
            env = Monitor(env, info_keywords=("is_success", "start"))
            env.reset(seed=args.seed * 1000 + rank)
            return env

        return make

    envs = SubprocVecEnv([factory(r) for r in range(args.envs)])
    envs = VecNormalize(envs, gamma=args.gamma, clip_obs=10.0)
    net = [int(x) for x in args.net.split(",")]
    model = PPO(
        "MlpPolicy",
        envs,
        n_steps=args.n_steps,
        batch_size=args.batch,
        learning_rate=args.lr,
        gamma=args.gamma,
        gae_lambda=0.95,
        ent_coef=args.ent,
        policy_kwargs={"net_arch": {"pi": net, "vf": net}, "log_std_init": -0.5},
        verbose=0,
        seed=args.seed,
    )

    class Curriculum(BaseCallback):
        """The learning curve per rollout, the curriculum's stage, and the checkpoints."""

        def __init__(self) -> None:
            super().__init__()
            self.stage = 0
            self.rows: list[dict] = []
            self.recent: dict[str, list[float]] = {k: [] for k in kinds}
            self._eps: list[tuple[str, float, float]] = []
            self._saved = 0
            self._t0 = time.time()

        def _on_training_start(self) -> None:
            self.training_env.env_method("set_weights", stage_weights(0, len(kinds)))

        def _on_step(self) -> bool:
            for info in self.locals["infos"]:
                if "episode" in info:
                    ok = float(info["is_success"])
                    self._eps.append((info["start"], ok, float(info["episode"]["r"])))
                    self.recent[info["start"]] = [*self.recent[info["start"]], ok][-50:]
            if args.max_minutes and time.time() - self._t0 > 60.0 * args.max_minutes:
                print(f"wall time spent at {self.num_timesteps} steps", flush=True)
                return False
            return True

        def _on_rollout_end(self) -> None:
            row = {
                "steps": self.num_timesteps,
                "wall_s": round(time.time() - self._t0, 1),
                "stage": self.stage,
                "episodes": len(self._eps),
            }
            for k in kinds:
                mine = [(ok, r) for kind, ok, r in self._eps if kind == k]
                if mine:
                    row[f"success_{k}"] = float(np.mean([ok for ok, _ in mine]))
                    row[f"return_{k}"] = float(np.mean([r for _, r in mine]))
                    row[f"episodes_{k}"] = len(mine)
            self.rows.append(row)
            self._eps = []
            print(json.dumps(row), flush=True)
            self._maybe_advance()
            if self.num_timesteps - self._saved >= args.save_every:
                self.save()

        def _maybe_advance(self) -> None:
            s = self.stage
            if s >= len(kinds) - 1:
                return
            rec = self.recent[kinds[s]]
            good = len(rec) >= 50 and np.mean(rec) >= advance[min(s, len(advance) - 1)]
            late = self.num_timesteps >= shares[min(s, len(shares) - 1)] * args.steps
            if good or late:
                self.stage = s + 1
                self.training_env.env_method("set_weights", stage_weights(s + 1, len(kinds)))
                why = "success" if good else "share of steps"
                print(f"curriculum: {kinds[s + 1]} at {self.num_timesteps} ({why})", flush=True)

        def save(self) -> None:
            self._saved = self.num_timesteps
            self.model.save(out / "ppo_shoot.zip")
            self.training_env.save(str(out / "vecnormalize.pkl"))
            meta = {"args": {k: str(v) for k, v in vars(args).items()}, "env": env_kwargs}
            (out / "curve.json").write_text(json.dumps({**meta, "rows": self.rows}, indent=1))
            plot(self.rows, kinds, out / "learning_curve.png")

    cb = Curriculum()
    t0 = time.time()
    model.learn(total_timesteps=args.steps, callback=cb)
    cb.save()
    wall = time.time() - t0
    envs.close()
    result = evaluate(out, env_kwargs, args.eval_start, args.episodes, args.repeat)
    result.update({"steps": int(model.num_timesteps), "train_wall_s": round(wall, 1)})
    (out / "result.json").write_text(json.dumps(result, indent=2))
    print(json.dumps(result), flush=True)


def evaluate(ckpt: Path, env_kwargs: dict, start: str, episodes: int, repeat: int) -> dict:
    """The checkpoint's deterministic policy and the scripted striker from the same
    ``episodes`` starts of kind ``start`` (seeds 10000 on): their goals and success rates."""
    import gymnasium as gym
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import omnisoccer.envs  # noqa: F401

    model = PPO.load(ckpt / "ppo_shoot.zip", device="cpu")
    dummy = DummyVecEnv([lambda: gym.make("omnisoccer/Shoot-v0", **env_kwargs)])
    norm = VecNormalize.load(str(ckpt / "vecnormalize.pkl"), dummy)
    norm.training = False
    env = gym.make("omnisoccer/Shoot-v0", start=start, **env_kwargs).unwrapped
    scored = baseline = 0
    t_ppo, t_scripted = [], []
    t0 = time.time()
    for k in range(episodes):
        obs, _ = env.reset(seed=10_000 + k)
        term = trunc = False
        while not (term or trunc):
            action = model.predict(norm.normalize_obs(obs[None]), deterministic=True)[0][0]
            for _ in range(repeat):
                obs, _, term, trunc, info = env.step(action)
                if term or trunc:
                    break
        scored += info["is_success"]
        if info["is_success"]:
            t_ppo.append(info["t"])
        env.reset(seed=10_000 + k)  # the same start, the team's scripted striker
        while True:
            _, _, term, trunc, info = env.step_scripted()
            if term or trunc:
                break
        baseline += info["is_success"]
        if info["is_success"]:
            t_scripted.append(info["t"])
    return {
        "env": env_kwargs,
        "eval_start": start,
        "episodes": episodes,
        "seeds": [10_000, 10_000 + episodes - 1],
        "ppo_goals": int(scored),
        "ppo_success": scored / episodes,
        "ppo_median_goal_s": float(np.median(t_ppo)) if t_ppo else None,
        "scripted_goals": int(baseline),
        "scripted_success": baseline / episodes,
        "scripted_median_goal_s": float(np.median(t_scripted)) if t_scripted else None,
        "eval_wall_s": round(time.time() - t0, 1),
    }


def plot(rows: list[dict], kinds, path: Path, window: int = 100) -> None:
    """Success rate and mean return per start kind, each over the last ``window`` episodes of
    that kind (weighted by the rollouts' episode counts), against the decisions; dashed: the
    curriculum moves on."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if not rows:
        return
    fig, (ax, bx) = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
    for k in kinds:
        mine = [r for r in rows if r.get(f"episodes_{k}")]
        pts = []
        for j, r in enumerate(mine):
            n = ok = ret = 0.0
            for q in reversed(mine[: j + 1]):
                m = q[f"episodes_{k}"]
                n, ok, ret = n + m, ok + m * q[f"success_{k}"], ret + m * q[f"return_{k}"]
                if n >= window:
                    break
            pts.append((r["steps"], ok / n, ret / n))
        if pts:
            s, ok, ret = zip(*pts, strict=True)
            ax.plot(s, ok, label=f"{k} starts")
            bx.plot(s, ret, label=f"{k} starts")
    for r0, r1 in itertools.pairwise(rows):
        if r1["stage"] != r0["stage"]:
            for a in (ax, bx):
                a.axvline(r1["steps"], color="grey", lw=0.8, ls="--")
    ax.set_ylabel(f"success rate (last {window})")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=8)
    bx.set_ylabel(f"mean return (last {window})")
    bx.set_xlabel("PPO decisions (10 Hz; dashed: the curriculum moves on)")
    ax.set_title("PPO on omnisoccer/Shoot-v0, curriculum spot -> near -> far")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
