"""Train Shoot-v0 with Stable-Baselines3 PPO from short starts in front of the goal, then score
the trained policy against the team's scripted ``shoot`` behaviour from the same starts.

Needs the ``rl`` extra (``pip install -e '.[rl]'``: Stable-Baselines3 and torch)::

    OMP_NUM_THREADS=1 python examples/train_shoot.py --envs 2 --max-minutes 55 \
        --curriculum mouth,spot --weights 1,1 --limits 3,3 --repeat 1 --n-steps 1024 \
        --ball-to-goal 0.1 --robot-to-ball 0 --eval-starts far,near,spot,mouth \
        --eval-limits 10,6,3,3 --episodes 50,50,100,100 --out out/train_shoot

(the defaults are this recipe). What it does:

- **Starts** (``--curriculum``, ``--weights``): each episode's start kind is drawn from fixed
  weights over the kinds, by default ``"mouth"`` (the ball resting in one of the robot's
  kickers, 2-5 m from the goal line, that kicker up to 45 deg off the line to the goal's
  centre) and ``"spot"`` (the robot 0.45 m behind the ball on the line to the goal's centre,
  turned up to 30 deg off it), half each, 3 s episodes (``--limits``; the scripted striker
  scores from these within about 1 s). ``--weights stages`` is the staged curriculum instead
  (e.g. ``--curriculum spot,near,far --limits 3,6,10``): the mix moves on from one kind to the
  next when the rollouts of the current kind score often enough (``--advance``) or when its
  share of the steps is spent (``--stage-share``), a quarter of the episodes keep drawing the
  earlier kinds.
- **A decision every** ``--repeat`` **control cycles** (1: each 30 Hz planning cycle), the
  rewards of the cycles summed.
- **Rewards**: the goal's +-1 and the shaping ``--ball-to-goal`` (0.1 per metre the ball
  moves towards the goal; ``--robot-to-ball`` off: it would charge a kick for the ball
  leaving the robot), observations and rewards normalized (``VecNormalize``).
- **The environment**: truth observations, ``stack="truth"`` (perception from the simulator:
  about twice the steps per second; the stations, the keeper's behaviour, the controllers,
  the physics and the referee run as in the full stack), the realistic world.
- **Kickstart** (``--kickstart N``, off by default): before PPO, the scripted striker plays
  ``N`` episodes from each start kind (seeds 50000 on); the observation statistics come from
  them, the policy's mean action is fitted to their labels (``ShootEnv.scripted_action``: the
  twist the striker's controller commands, in the robot frame, and its planned kick; the
  kick cycles weighted ``--bc-kick-weight``) and the value net to their returns,
  ``--bc-epochs`` passes; PPO trains on from there (with ``--bc-anchor K``, ``K`` steps
  of the imitation loss after each rollout hold the policy near the demonstrations;
  ``--twist-log-std`` starts the twist's exploration noise apart from the kick scores'). The
  demonstrations are saved as ``demos.npz`` (``--demos FILE`` takes them from a file instead
  of playing them), the clone alone in ``clone/`` beside the checkpoint (score it with
  ``--evaluate DIR/clone``). With ``--recover R`` the clone is trained on for ``R`` rounds
  of data aggregated as in DAgger (Ross, Gordon and Bagnell 2011): each round the clone
  plays the first part of ``--recover-episodes`` episodes per start kind (a time drawn
  uniformly over the episode's) and the scripted striker takes over; its cycles from the
  states the clone led to join the demonstrations, ``--recover-epochs`` passes over them all
  follow, and each round's clone is saved (``clone_<r>/``) and scored (its ``result.json``).
- **Checkpoints as it goes**: every ``--save-every`` steps ``ppo_shoot.zip`` (the policy),
  ``vecnormalize.pkl`` (the observation statistics), ``curve.json`` and
  ``learning_curve.png`` (per rollout: the success rate and the mean return of its episodes,
  per start kind, and the curriculum's stage).
- **Evaluation** (per kind of ``--eval-starts``: ``--episodes`` starts, seeds 10000 on,
  episodes of ``--eval-limits`` s; the kinds in ``--envs`` processes): the deterministic
  policy, then the team's scripted striker from the same starts, against the same keeper: the
  learner's robot played by its stack (its station assigns it the attacker's role, its
  Behaviour Engine runs ``shoot``; ``ShootEnv.step_scripted``). ``result.json`` holds per kind
  both goals, success rates and 95 % Wilson intervals. ``--evaluate DIR`` scores a saved
  checkpoint without training (with the environment and ``--repeat`` of its ``curve.json``;
  ``--obs``, ``--stack`` or ``--realism`` given change that environment, e.g. a policy trained
  on truth scored on belief observations through the full stack, into
  ``result_<obs>_<stack>_<realism>.json``). ``--hand-over 45,15`` adds per value an arm
  ``skill<deg>``: the scripted striker with the policy as its finisher, playing each cycle the
  skill gate (``omnisoccer.envs.skill.SkillGate`` with that ``line_deg``) holds.
  ``--twist-noise=-3,-1.5`` adds per value an arm ``ppo_twist<x>``: the policy with Gaussian
  noise of log std ``x`` on its twist each decision, as PPO explores.
- **Training on** (``--resume DIR``): from a checkpoint, with its environment, decision period,
  observation statistics and learning curve, ``--steps`` decisions more, into ``--out``; from
  its starts too unless ``--curriculum``, ``--limits`` or ``--weights`` name others (e.g. the
  ``"handover"`` starts: where the scripted striker's approach enters a skill gate).
- **Export** (``--evaluate DIR --export FILE.npz``): the checkpoint as a NumPy policy with the
  skill gate (``omnisoccer.envs.mlp``; the defaults, or ``--hand-over``'s first line and
  ``--gate``'s fields), checked against the library's actions; it plays
  in a match with ``omnisoccer match --policy ROBOT=FILE.npz``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import math
import time
from collections.abc import Sequence
from pathlib import Path

import numpy as np

KINDS = ("mouth", "spot", "near", "far", "handover")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--steps", type=int, default=1_000_000, help="PPO decisions (each --repeat cycles)"
    )
    ap.add_argument("--envs", type=int, default=2, help="environments in parallel")
    ap.add_argument("--obs", choices=("truth", "belief"), help="observations (default truth)")
    ap.add_argument("--stack", choices=("truth", "full"), help="perception (default truth)")
    ap.add_argument("--realism", help="realism profile (default realistic)")
    ap.add_argument(
        "--start-seen",
        action="store_true",
        help="episodes start once the robot's belief has the ball, the robot held still before "
        "(the environments' start_seen: where a hand-over starts)",
    )
    ap.add_argument(
        "--curriculum", default="mouth,spot", help="start kinds in order (comma separated)"
    )
    ap.add_argument("--limits", default="3,3", help="episode time limit per --curriculum kind (s)")
    ap.add_argument(
        "--weights",
        default="1,1",
        help="fixed start-kind weights over --curriculum (comma separated); 'stages': the "
        "staged curriculum (--advance, --stage-share)",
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
    ap.add_argument("--repeat", type=int, default=1, help="control cycles an action holds")
    ap.add_argument("--ball-to-goal", type=float, default=0.1, help="shaping (reward per m)")
    ap.add_argument("--robot-to-ball", type=float, default=0.0, help="shaping (reward per m)")
    ap.add_argument("--aim", type=float, default=0.0, help="aim shaping (reward per rad)")
    ap.add_argument(
        "--kick-margin", type=float, default=0.0, help="a kick fires only above this margin"
    )
    ap.add_argument(
        "--kickstart",
        type=int,
        default=0,
        help="scripted episodes per --curriculum kind the policy imitates before PPO (0: none)",
    )
    ap.add_argument(
        "--demos",
        type=Path,
        help="--kickstart's demonstrations from this file (a run's demos.npz), not played anew",
    )
    ap.add_argument("--bc-epochs", type=int, default=30, help="--kickstart's passes over them")
    ap.add_argument(
        "--bc-kick-weight",
        type=float,
        default=10.0,
        help="--kickstart's weight of a kick's scores in the imitation loss (kicks are rare)",
    )
    ap.add_argument(
        "--bc-anchor",
        type=int,
        default=0,
        help="with --kickstart: imitation steps (batches of 256 cycles) after each rollout",
    )
    ap.add_argument(
        "--recover",
        type=int,
        default=0,
        help="with --kickstart: rounds in which the clone plays each episode's first cycles "
        "and the scripted striker takes over, its cycles added to the demonstrations",
    )
    ap.add_argument(
        "--recover-episodes",
        type=int,
        default=500,
        help="--recover's episodes per --curriculum kind and round",
    )
    ap.add_argument(
        "--recover-epochs", type=int, default=30, help="--recover's passes after each round"
    )
    ap.add_argument(
        "--sde",
        type=int,
        default=0,
        help="state-dependent exploration (SB3's use_sde), its noise redrawn every this many "
        "decisions (0: off, independent noise each decision)",
    )
    ap.add_argument("--log-std-init", type=float, default=-0.5, help="the policy's initial log std")
    ap.add_argument(
        "--twist-log-std",
        type=float,
        help="the initial log std of the twist's three entries alone (default --log-std-init; "
        "the kick scores keep --log-std-init)",
    )
    ap.add_argument("--n-steps", type=int, default=1024, help="PPO rollout per environment")
    ap.add_argument("--batch", type=int, default=128)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--gamma", type=float, default=0.99)
    ap.add_argument("--ent", type=float, default=0.0, help="entropy coefficient")
    ap.add_argument("--net", default="128,128", help="hidden layers of policy and value nets")
    ap.add_argument(
        "--episodes",
        default="50,50,100,100",
        help="evaluation episodes (one, or one per --eval-starts)",
    )
    ap.add_argument(
        "--eval-starts",
        default="far,near,spot,mouth",
        help=f"start kinds to evaluate from (of {KINDS}; the longest first)",
    )
    ap.add_argument(
        "--eval-limits", default="10,6,3,3", help="their time limits (s; 'env': Shoot-v0's)"
    )
    ap.add_argument("--save-every", type=int, default=8192, help="checkpoint period (steps)")
    ap.add_argument("--max-minutes", type=float, help="stop training after this wall time")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("out/train_shoot"))
    ap.add_argument("--evaluate", type=Path, help="only score the checkpoint in this directory")
    ap.add_argument(
        "--resume",
        type=Path,
        help="train on from the checkpoint in this directory (its environment, decision "
        "period, learning curve, and the starts unless --curriculum, --limits, --weights "
        "are given) for --steps more decisions, into --out",
    )
    ap.add_argument(
        "--late",
        default="",
        help="also score the policy alone after holding still for this many decisions from "
        "the start, one arm per value (comma separated; arm ppo_late<n>)",
    )
    ap.add_argument(
        "--twist-noise",
        default="",
        help="also score the policy with Gaussian noise of this log std added to its twist "
        "entries each decision (as PPO explores), one arm per value (comma separated; arm "
        "ppo_twist<x>)",
    )
    ap.add_argument(
        "--gate",
        default="",
        help="the finisher arms' and --export's skill gate fields other than line_deg (e.g. "
        "'robot_speed_max=1e9,turn_rate_max=1e9'; default: the gate's defaults)",
    )
    ap.add_argument(
        "--hand-over",
        nargs="?",
        const="45",
        help="also score the scripted striker with the policy as its finisher inside the "
        "skill gate (omnisoccer.envs.skill), one arm per gate's line_deg (comma separated; "
        "45: the default gate)",
    )
    ap.add_argument(
        "--export",
        type=Path,
        help="write the checkpoint of --evaluate as a NumPy policy with the skill gate (.npz, "
        "omnisoccer.envs.mlp) to this file, and stop",
    )
    args = ap.parse_args()
    # With --evaluate, --obs, --stack and --realism given override the checkpoint's own.
    chosen = {k: getattr(args, k) for k in ("obs", "stack", "realism") if getattr(args, k)}
    if args.start_seen:
        chosen["start_seen"] = True
    env_kwargs = {
        "obs": "truth",
        "stack": "truth",
        "realism": "realistic",
        **chosen,
        "ball_to_goal_weight": args.ball_to_goal,
        "robot_to_ball_weight": args.robot_to_ball,
        "aim_weight": args.aim,
        "kick_margin": args.kick_margin,
    }
    if args.export is not None and args.evaluate is None:
        raise SystemExit("--export: give the checkpoint's directory with --evaluate")
    if args.evaluate is not None:
        saved = args.evaluate / "curve.json"
        if saved.exists():  # the checkpoint's own environment, decision period, episodes
            meta = json.loads(saved.read_text())
            env_kwargs, args.repeat = {**meta["env"], **chosen}, int(meta["args"]["repeat"])
            args.limits = meta["args"]["limits"]
        if args.export is not None:
            horizon = max(float(x) for x in args.limits.split(","))
            gate = gate_fields(args)
            if args.hand_over:  # its first line_deg
                gate["line_deg"] = float(args.hand_over.split(",")[0])
            export(args.evaluate, env_kwargs, args.export, {**gate, "horizon_s": horizon})
            return
        result = evaluate_all(args.evaluate, env_kwargs, args)
        name = "result.json"
        if chosen:
            e = env_kwargs
            seen = "_seen" if e.get("start_seen") else ""
            name = f"result_{e['obs']}_{e['stack']}_{Path(e['realism']).stem}{seen}.json"
        (args.evaluate / name).write_text(json.dumps(result, indent=2))
        plot_result(result, (args.evaluate / name).with_suffix(".png"))
        print(json.dumps(result))
        return
    eval_plan(args)  # a bad --eval-starts, --eval-limits or --episodes fails before training
    if (args.bc_anchor or args.recover) and not args.kickstart:
        raise SystemExit("--bc-anchor, --recover: the demonstrations come from --kickstart")
    if args.twist_log_std is not None and (args.sde or args.resume is not None):
        raise SystemExit(
            "--twist-log-std: not with --sde (its noise has no such entries), --resume"
        )
    if args.kickstart and (args.repeat != 1 or args.resume is not None):
        raise SystemExit("--kickstart: the labels are per control cycle (--repeat 1), no --resume")
    rows: list[dict] = []
    if args.resume is not None:
        meta = json.loads((args.resume / "curve.json").read_text())
        env_kwargs, rows = meta["env"], meta["rows"]
        for key in ("curriculum", "limits", "weights", "advance", "stage_share"):
            if getattr(args, key) == ap.get_default(key):  # not given: the checkpoint's
                setattr(args, key, meta["args"][key])
        args.repeat = int(meta["args"]["repeat"])  # the rest lives in the checkpoint
    train(args, env_kwargs, rows)


def eval_plan(args) -> list[tuple[str, float | None, int]]:
    """(start kind, time limit (s) or None: the environment's, episodes) of every
    evaluation."""
    kinds = args.eval_starts.split(",")
    for k in kinds:
        if k not in KINDS:
            raise SystemExit(f"--eval-starts {k!r}: choose from {KINDS}")
    env_limits = args.eval_limits in (None, "env")
    limits = [] if env_limits else [float(x) for x in args.eval_limits.split(",")]
    if limits and len(limits) != len(kinds):
        raise SystemExit("--eval-limits: one per --eval-starts kind")
    episodes = [int(x) for x in args.episodes.split(",")]
    if len(episodes) == 1:
        episodes *= len(kinds)
    if len(episodes) != len(kinds):
        raise SystemExit("--episodes: one, or one per --eval-starts kind")
    return list(zip(kinds, limits or [None] * len(kinds), episodes, strict=True))


def evaluate_all(ckpt: Path, env_kwargs: dict, args) -> dict:
    """:func:`evaluate` from every start kind of ``--eval-starts``, in ``--envs`` processes
    (the kinds in their order: give the longest first)."""
    plan = eval_plan(args)
    lines = [float(x) for x in args.hand_over.split(",")] if args.hand_over else []
    gate = gate_fields(args)
    late = [int(x) for x in args.late.split(",") if x]
    noise = [float(x) for x in args.twist_noise.split(",") if x]
    calls = [
        (evaluate, ckpt, env_kwargs, k, limit, n, args.repeat, lines, gate, late, noise)
        for k, limit, n in plan
    ]
    return {"env": env_kwargs, "results": in_processes(calls, args.envs)}


def score_clone(clone: Path, env_kwargs: dict, args, round_: int) -> None:
    """:func:`evaluate_all` of a ``--recover`` round's clone into its ``result.json``, and a
    line of its goals per start kind."""
    result = evaluate_all(clone, env_kwargs, args)
    (clone / "result.json").write_text(json.dumps(result, indent=2))
    row: dict = {"recover_round": round_}
    for res in result["results"]:
        k = res["eval_start"]
        row[f"clone_goals_{k}"] = res["ppo_goals"]
        row[f"scripted_goals_{k}"] = res["scripted_goals"]
    print(json.dumps(row), flush=True)


def in_processes(calls: Sequence[tuple], processes: int) -> list:
    """The results of ``calls`` (each ``(function, *arguments)``), in their order, run in at
    most ``processes`` spawned processes (each imports the library afresh)."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    ctx = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max(1, min(processes, len(calls))), mp_context=ctx) as pool:
        jobs = [pool.submit(*call) for call in calls]
        return [j.result() for j in jobs]


def gate_fields(args) -> dict[str, float]:
    """The skill gate's fields that ``--gate`` sets (``name=value`` pairs)."""
    return {k: float(v) for k, v in (kv.split("=") for kv in args.gate.split(",") if kv)}


def paired(arm: list, baseline: list) -> dict:
    """Two arms' outcomes from the same starts (per episode: a goal's time or None): the
    starts only ``arm`` scores from, those only ``baseline`` scores from, and the exact
    McNemar test's two-sided p-value (a binomial test of the discordant starts at 1/2)."""
    from scipy import stats

    only_arm = sum(a is not None and b is None for a, b in zip(arm, baseline, strict=True))
    only_base = sum(a is None and b is not None for a, b in zip(arm, baseline, strict=True))
    n = only_arm + only_base
    p = float(stats.binomtest(only_arm, n, 0.5).pvalue) if n else 1.0
    return {"only_arm": only_arm, "only_scripted": only_base, "mcnemar_p": round(p, 4)}


def wilson(k: int, n: int, z: float = 1.96) -> list[float]:
    """The Wilson score interval (95 % for ``z`` 1.96) of ``k`` successes in ``n``."""
    if n == 0:
        return [0.0, 1.0]
    p = k / n
    mid = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return [round(max(0.0, mid - half), 3), round(min(1.0, mid + half), 3)]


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


def train(args, env_kwargs: dict, rows: list[dict]) -> None:
    """PPO for ``--steps`` decisions, checkpoints as it goes, then the evaluation; from
    ``--resume``'s checkpoint (``rows``: its learning curve so far) when given."""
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
    staged = args.weights in (None, "stages")
    fixed = None if staged else [float(x) for x in args.weights.split(",")]
    if fixed and len(fixed) != len(kinds):
        raise SystemExit("--weights: one per --curriculum kind")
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
    if args.resume is not None:  # its observation statistics, still learning
        envs = VecNormalize.load(str(args.resume / "vecnormalize.pkl"), envs)
        model = PPO.load(args.resume / "ppo_shoot.zip", env=envs, device="cpu")
    else:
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
            use_sde=args.sde > 0,
            sde_sample_freq=args.sde,
            policy_kwargs={
                "net_arch": {"pi": net, "vf": net},
                "log_std_init": args.log_std_init,
            },
            verbose=0,
            seed=args.seed,
        )
        if args.twist_log_std is not None:
            with torch.no_grad():  # the twist leads the action (omnisoccer.envs.pilot)
                model.policy.log_std[:3] = args.twist_log_std

    if args.kickstart:
        if args.demos is not None:
            demos = dict(np.load(args.demos))
        else:
            demos = demonstrations(kinds, limits, env_kwargs, args)
            np.savez(out / "demos.npz", **demos)
        imitation = kickstart(model, envs, demos, args)
        meta = {"args": {k: str(v) for k, v in vars(args).items()}, "env": env_kwargs}

        def save_clone(name: str) -> Path:
            """The policy as it stands, a checkpoint of its own in ``out / name``."""
            (out / name).mkdir(exist_ok=True)
            model.save(out / name / "ppo_shoot.zip")
            envs.save(str(out / name / "vecnormalize.pkl"))
            (out / name / "curve.json").write_text(json.dumps({**meta, "rows": []}, indent=1))
            return out / name

        clone = save_clone("clone")  # the clone alone, for --evaluate
        if args.recover:  # the rounds' starting point, scored as they are
            score_clone(clone, env_kwargs, args, 0)
        for r in range(1, args.recover + 1):
            seed = 100_000 * r  # clear of the first demonstrations' and of each other's
            more = demonstrations(kinds, limits, env_kwargs, args, seed, clone)
            demos = {key: np.concatenate([demos[key], more[key]]) for key in DEMO_KEYS}
            np.savez(out / "demos.npz", **demos)
            imitation = imitate(model, envs, demos, args, args.recover_epochs)
            clone = save_clone(f"clone_{r}")
            score_clone(clone, env_kwargs, args, r)

    class Curriculum(BaseCallback):
        """The learning curve per rollout, the curriculum's stage, and the checkpoints."""

        def __init__(self) -> None:
            super().__init__()
            self.stage = rows[-1]["stage"] if rows else 0
            self.rows: list[dict] = list(rows)
            self.recent: dict[str, list[float]] = {k: [] for k in kinds}
            self._eps: list[tuple[str, float, float]] = []
            self._saved = model.num_timesteps
            self._t0 = time.time()
            self._wall0 = rows[-1]["wall_s"] if rows else 0.0  # the resumed run's time

        def _on_training_start(self) -> None:
            weights = fixed or stage_weights(self.stage, len(kinds))
            self.training_env.env_method("set_weights", weights)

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
                "wall_s": round(self._wall0 + time.time() - self._t0, 1),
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
            if args.bc_anchor:  # the policy held near the demonstrations
                row["imitation_loss"] = round(imitation.steps(args.bc_anchor, False), 5)
            print(json.dumps(row), flush=True)
            self._maybe_advance()
            if self.num_timesteps - self._saved >= args.save_every:
                self.save()

        def _maybe_advance(self) -> None:
            s = self.stage
            if fixed or s >= len(kinds) - 1:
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
    model.learn(total_timesteps=args.steps, callback=cb, reset_num_timesteps=args.resume is None)
    cb.save()
    wall = time.time() - t0
    envs.close()
    result = evaluate_all(out, env_kwargs, args)
    result.update({"steps": int(model.num_timesteps), "train_wall_s": round(wall, 1)})
    scripted = {r["eval_start"]: r["scripted_success"] for r in result["results"]}
    plot(cb.rows, kinds, out / "learning_curve.png", scripted=scripted)
    (out / "result.json").write_text(json.dumps(result, indent=2))
    plot_result(result, out / "result.png")
    print(json.dumps(result), flush=True)


def demonstrate(
    kind: str,
    limit: float,
    episodes: int,
    seed: int,
    env_kwargs: dict,
    clone: Path | None = None,
) -> dict:
    """The scripted striker's ``episodes`` episodes from ``kind`` starts (seeds ``seed`` on,
    ``limit`` s): per control cycle the observation before it, its label
    (``ShootEnv.scripted_action``), its reward and whether the episode ended there; the
    episodes it played and its goals.

    With ``clone`` (a checkpoint directory) the striker takes over from that deterministic
    policy, which plays each episode first for a time drawn uniformly from [0, ``limit``) s
    (the draws seeded by ``seed``): the striker's cycles on from the states the policy leads
    to (DAgger, Ross et al. 2011, labels the policy's own states; here the first state after
    the take-over is one). An episode the policy ends first gives none.
    """
    from omnisoccer.envs import ShootEnv

    env = ShootEnv(start=kind, time_limit_s=limit, **env_kwargs)
    act = None if clone is None else deterministic(clone, env_kwargs)
    hand_over = np.random.default_rng(seed).uniform(0.0, limit, episodes)
    obs_l, act_l, rew_l, end_l, played, goals = [], [], [], [], 0, 0
    for k in range(episodes):
        obs, _ = env.reset(seed=seed + k)
        term = trunc = False
        while act is not None and not (term or trunc) and env.episode.t < hand_over[k]:
            obs, _, term, trunc, _ = env.step(act(obs))
        played += not (term or trunc)
        while not (term or trunc):
            obs_l.append(obs)
            obs, r, term, trunc, info = env.step_scripted()
            act_l.append(env.scripted_action())
            rew_l.append(r)
            end_l.append(term or trunc)
            goals += bool(info["is_success"])
    return {
        "obs": np.asarray(obs_l, np.float64).reshape(-1, env.observation_space.shape[0]),
        "act": np.asarray(act_l, np.float32).reshape(-1, env.action_space.shape[0]),
        "rew": np.asarray(rew_l, np.float64),
        "end": np.asarray(end_l, bool),
        "played": played,
        "goals": goals,
        "episodes": episodes,
    }


def demonstrations(
    kinds: Sequence[str],
    limits: Sequence[float],
    env_kwargs: dict,
    args,
    seed: int = 50_000,
    clone: Path | None = None,
) -> dict:
    """:func:`demonstrate` (``clone`` taken over from, if given) per start kind, seeds ``seed``
    on (clear of the evaluation's and the export's): ``--kickstart`` episodes, or with
    ``clone`` ``--recover-episodes``; the kinds in ``--envs`` processes, joined."""
    n = args.kickstart if clone is None else args.recover_episodes
    calls = [
        (demonstrate, k, t, n, seed, env_kwargs, clone) for k, t in zip(kinds, limits, strict=True)
    ]
    parts = in_processes(calls, args.envs)
    for k, part in zip(kinds, parts, strict=True):
        row = {"demonstrations": k, "episodes": part["episodes"]}
        if clone is not None:
            row.update({"taken_over_from": str(clone), "taken_over": part["played"]})
        row.update({"scripted_goals": part["goals"], "cycles": len(part["obs"])})
        print(json.dumps(row), flush=True)
    return {key: np.concatenate([p[key] for p in parts]) for key in DEMO_KEYS}


DEMO_KEYS = ("obs", "act", "rew", "end")  # a demonstration's arrays, per control cycle


class Imitation:
    """The imitation loss over demonstrations, in batches of ``batch`` cycles.

    Per cycle: the squared error of the policy's mean twist (three entries), plus that of its
    kick scores times ``kick_weight`` on the cycles that kick (a few in a hundred: unweighted,
    the clone seldom kicks), plus (``with_value``) the value's squared error against
    ``value``. ``x`` are the normalized observations, ``y`` the labels.
    """

    def __init__(self, policy, x, y, value, kick_weight: float, seed: int, lr: float) -> None:
        import torch

        self.policy, self.x, self.y = policy, x, y
        self.v = torch.as_tensor(value, dtype=torch.float32)
        kicks = torch.as_tensor(np.argmax(y.numpy()[:, 3:], axis=1) > 0)
        self.w = torch.where(kicks, kick_weight, 1.0)
        self.opt = torch.optim.Adam(policy.parameters(), lr=lr)
        self.gen = torch.Generator().manual_seed(seed)

    def steps(self, n: int | None, with_value: bool, batch: int = 256) -> float:
        """``n`` gradient steps on random batches (None: one pass over every cycle); the mean
        loss."""
        import torch

        order = torch.randperm(len(self.x), generator=self.gen)
        starts = range(0, len(self.x), batch)
        if n is not None:
            starts = [int(i) * batch % len(self.x) for i in range(n)]
        total = 0.0
        p = self.policy
        for i in starts:
            b = order[i : i + batch]
            pi, vf = p.mlp_extractor(p.extract_features(self.x[b]))
            err = (p.action_net(pi) - self.y[b]) ** 2
            loss = (err[:, :3].mean(dim=1) + self.w[b] * err[:, 3:].mean(dim=1)).mean()
            if with_value:
                loss = loss + ((p.value_net(vf)[:, 0] - self.v[b]) ** 2).mean()
            self.opt.zero_grad()
            loss.backward()
            self.opt.step()
            total += loss.item()
        return total / len(starts)


def kickstart(model, envs, demos: dict, args) -> Imitation:
    """Start PPO from the scripted striker: the observation statistics of ``envs``
    (``VecNormalize``) from the demonstrations, and the return statistics from the same
    episodes' discounted returns (so PPO's first rollouts see the scale the value learnt),
    then ``--bc-epochs`` passes of :func:`imitate`. Returns its loss, for ``--bc-anchor``."""
    obs, rew, end = demos["obs"], demos["rew"], demos["end"]
    rms = envs.obs_rms
    rms.mean, rms.var, rms.count = obs.mean(axis=0), obs.var(axis=0), float(len(obs))
    running, seen = 0.0, []  # VecNormalize's discounted return, per cycle
    for r, e in zip(rew, end, strict=True):
        running = running * args.gamma + r
        seen.append(running)
        running = 0.0 if e else running
    ret = envs.ret_rms
    ret.mean, ret.var, ret.count = float(np.mean(seen)), float(np.var(seen)), float(len(seen))
    return imitate(model, envs, demos, args, args.bc_epochs)


def imitate(model, envs, demos: dict, args, epochs: int) -> Imitation:
    """``epochs`` passes of the :class:`Imitation` loss over ``demos``, the observations and
    rewards scaled by ``envs``' statistics as they stand: the policy's mean action against the
    labels, the value against the demonstrations' returns to go of the scaled rewards (none
    past an episode's end). Returns the loss, its steps then at PPO's learning rate."""
    import torch

    obs, act, rew, end = demos["obs"], demos["act"], demos["rew"], demos["end"]
    ret = envs.ret_rms
    scaled = np.clip(rew / np.sqrt(ret.var + envs.epsilon), -envs.clip_reward, envs.clip_reward)
    value = np.empty(len(rew))
    later = 0.0
    for i in range(len(rew) - 1, -1, -1):
        later = scaled[i] + (0.0 if end[i] else args.gamma * later)
        value[i] = later
    x = torch.as_tensor(envs.normalize_obs(obs), dtype=torch.float32)
    imitation = Imitation(
        model.policy, x, torch.as_tensor(act), value, args.bc_kick_weight, args.seed, 1e-3
    )
    for epoch in range(epochs):
        loss = imitation.steps(None, with_value=True)
        print(json.dumps({"imitation_epoch": epoch, "loss": round(loss, 5)}), flush=True)
    for group in imitation.opt.param_groups:  # the anchor's steps go at PPO's pace
        group["lr"] = args.lr
    return imitation


def load_checkpoint(ckpt: Path, env_kwargs: dict):
    """(the PPO model, its observation normalization) of checkpoint directory ``ckpt``."""
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    import omnisoccer.envs  # noqa: F401

    torch.set_num_threads(1)
    model = PPO.load(ckpt / "ppo_shoot.zip", device="cpu")
    dummy = DummyVecEnv([lambda: gym.make("omnisoccer/Shoot-v0", **env_kwargs)])
    norm = VecNormalize.load(str(ckpt / "vecnormalize.pkl"), dummy)
    norm.training = False
    return model, norm


def deterministic(ckpt: Path, env_kwargs: dict):
    """The deterministic policy of checkpoint directory ``ckpt``: observation -> action."""
    model, norm = load_checkpoint(ckpt, env_kwargs)

    def act(obs):
        return model.predict(norm.normalize_obs(obs[None]), deterministic=True)[0][0]

    return act


def export(ckpt: Path, env_kwargs: dict, path: Path, gate: dict, checks: int = 64) -> None:
    """Write checkpoint ``ckpt`` as an ``envs.mlp.MlpPolicy`` file with the skill gate of
    fields ``gate`` (the others the defaults; ``horizon_s``: its training episodes' longest,
    s), and ``checks``
    observations (from ``"spot"`` and ``"mouth"`` episodes played by the policy) with the
    library's own actions for them; fails if the NumPy policy's actions differ from the
    library's by more than 1e-5."""
    import gymnasium as gym

    from omnisoccer.envs.mlp import MlpPolicy
    from omnisoccer.envs.skill import SkillGate

    model, norm = load_checkpoint(ckpt, env_kwargs)
    state = {k: v.detach().numpy().astype(float) for k, v in model.policy.state_dict().items()}
    hidden = sorted(
        {int(k.split(".")[2]) for k in state if k.startswith("mlp_extractor.policy_net.")}
    )
    layers = [f"mlp_extractor.policy_net.{i}" for i in hidden] + ["action_net"]
    rms = norm.obs_rms
    observed, actions = [], []
    for kind in ("spot", "mouth"):  # ``checks`` of each, from whole episodes in turn
        env = gym.make("omnisoccer/Shoot-v0", start=kind, **env_kwargs).unwrapped
        target = len(observed) + checks
        for seed in itertools.count(20_000):
            obs, _ = env.reset(seed=seed)
            done = False
            while not done and len(observed) < target:
                act = model.predict(norm.normalize_obs(obs[None]), deterministic=True)[0][0]
                observed.append(obs)
                actions.append(act)
                obs, _, term, trunc, _ = env.step(act)
                done = term or trunc
            if len(observed) >= target:
                break
    pick = np.linspace(0, len(observed) - 1, checks).astype(int)  # spread over the episodes
    policy = MlpPolicy(
        tuple(state[f"{name}.weight"] for name in layers),
        tuple(state[f"{name}.bias"] for name in layers),
        np.asarray(rms.mean, float),
        np.asarray(rms.var, float),
        float(norm.clip_obs),
        float(norm.epsilon),
        float(env_kwargs.get("kick_margin", 0.0)),
        SkillGate(**gate),
        np.asarray(observed, np.float32)[pick],
        np.asarray(actions, np.float32)[pick],
    )
    worst = max(
        float(np.max(np.abs(policy(o) - a)))
        for o, a in zip(policy.check_obs, policy.check_actions, strict=True)
    )
    if worst > 1e-5:
        raise SystemExit(f"export: the NumPy policy differs from the library's by {worst}")
    policy.save(path)
    print(json.dumps({"export": str(path), "checks": checks, "max_abs_diff": worst}))


def evaluate(
    ckpt: Path,
    env_kwargs: dict,
    start: str,
    limit: float | None,
    episodes: int,
    repeat: int,
    hand_over: Sequence[float] = (),
    gate_fields: dict | None = None,
    late: Sequence[int] = (),
    twist_noise: Sequence[float] = (),
) -> dict:
    """The checkpoint's deterministic policy and the scripted striker from the same
    ``episodes`` starts of kind ``start`` (seeds 10000 on), episodes of ``limit`` s (None: the
    environment's): their goals, success rates and 95 % Wilson intervals. Per entry of
    ``hand_over`` also the scripted striker with the policy as its finisher (arm
    ``skill<deg>``): the policy plays each cycle the skill gate (``envs.skill``, the default
    one with that ``line_deg`` and ``gate_fields``) holds on the observation. Per entry ``n``
    of ``late`` also the policy alone from step ``n`` on, the robot held still before (arm
    ``ppo_late<n>``). Per entry ``x`` of ``twist_noise`` also the policy with independent
    Gaussian noise of standard deviation ``exp(x)`` added to its twist entries each decision
    and clipped to the space, as PPO's exploration does (arm ``ppo_twist<x>``; the draws
    seeded by the start's seed)."""
    import gymnasium as gym

    from omnisoccer.envs.skill import Handover, SkillGate

    act = deterministic(ckpt, env_kwargs)
    timed = {} if limit is None else {"time_limit_s": limit}
    env = gym.make("omnisoccer/Shoot-v0", start=start, **timed, **env_kwargs).unwrapped
    fields = gate_fields or {}
    gates = {f"skill{deg:g}": SkillGate(**{**fields, "line_deg": deg}) for deg in hand_over}
    # per arm and episode: the goal's time (s), or None
    goals: dict[str, list[float | None]] = {"ppo": [], "scripted": [], **{a: [] for a in gates}}
    goals.update({f"ppo_late{n}": [] for n in late})
    goals.update({f"ppo_twist{x:g}": [] for x in twist_noise})
    hold = env.codec.encode()  # standing still, no kick
    handovers: dict[str, list[int]] = {arm: [] for arm in gates}  # per episode
    t0 = time.time()
    for k in range(episodes):
        obs, _ = env.reset(seed=10_000 + k)
        term = trunc = False
        while not (term or trunc):
            action = act(obs)
            for _ in range(repeat):
                obs, _, term, trunc, info = env.step(action)
                if term or trunc:
                    break
        goals["ppo"].append(info["t"] if info["is_success"] else None)
        env.reset(seed=10_000 + k)  # the same start, the team's scripted striker
        while True:
            _, _, term, trunc, info = env.step_scripted()
            if term or trunc:
                break
        goals["scripted"].append(info["t"] if info["is_success"] else None)
        for n in late:
            obs, _ = env.reset(seed=10_000 + k)  # the same start, the policy from decision n
            for i in itertools.count():
                obs, _, term, trunc, info = env.step(hold if i < n else act(obs))
                if term or trunc:
                    break
            goals[f"ppo_late{n}"].append(info["t"] if info["is_success"] else None)
        for x in twist_noise:
            obs, _ = env.reset(seed=10_000 + k)  # the same start, the policy shaken
            draws, std = np.random.default_rng(10_000 + k), math.exp(x)
            while True:
                action = act(obs).copy()
                action[:3] = np.clip(action[:3] + std * draws.standard_normal(3), -1.0, 1.0)
                obs, _, term, trunc, info = env.step(action)
                if term or trunc:
                    break
            goals[f"ppo_twist{x:g}"].append(info["t"] if info["is_success"] else None)
        for arm, skill_gate in gates.items():
            obs, _ = env.reset(seed=10_000 + k)  # the same start, striker and finisher
            gate = Handover(skill_gate, env.episode.stack.agents[0].config.kickers.angles_deg)
            while True:
                if gate.update(obs, env.episode.t):
                    obs, _, term, trunc, info = env.step(act(gate.skill_obs(obs, env.episode.t)))
                else:
                    obs, _, term, trunc, info = env.step_scripted()
                if term or trunc:
                    break
            handovers[arm].append(gate.handovers)
            goals[arm].append(info["t"] if info["is_success"] else None)
    out = {
        "eval_start": start,
        "time_limit_s": env.options.time_limit_s,
        "episodes": episodes,
        "seeds": [10_000, 10_000 + episodes - 1],
        "gates": {arm: g.as_dict() for arm, g in gates.items()},
    }
    for arm, per_episode in goals.items():
        times = [t for t in per_episode if t is not None]
        n = len(times)
        out.update(
            {
                f"{arm}_goals": n,
                f"{arm}_success": n / episodes,
                f"{arm}_wilson95": wilson(n, episodes),
                f"{arm}_median_goal_s": float(np.median(times)) if times else None,
            }
        )
        if arm != "scripted":
            out[f"{arm}_vs_scripted"] = paired(per_episode, goals["scripted"])
    for arm, counts in handovers.items():
        out[f"{arm}_episodes_handed_over"] = int(sum(h > 0 for h in counts))
        out[f"{arm}_handovers"] = int(sum(counts))
    out["eval_wall_s"] = round(time.time() - t0, 1)
    return out


def plot_result(result: dict, path: Path) -> None:
    """The evaluation's success rates: per start kind a bar per arm (PPO, the scripted
    striker, each late, noise and finisher arm) with its 95 % Wilson interval."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = result["results"]
    arms = [k[: -len("_goals")] for k in rows[0] if k.endswith("_goals")]
    labels = {"ppo": "PPO alone", "scripted": "scripted striker"}
    width = 0.8 / len(arms)
    fig, ax = plt.subplots(figsize=(1.8 + 1.6 * len(rows), 3.6))
    for j, arm in enumerate(arms):
        x = np.arange(len(rows)) + (j - (len(arms) - 1) / 2) * width
        rate = np.array([r[f"{arm}_success"] for r in rows])
        lo, hi = np.array([r[f"{arm}_wilson95"] for r in rows]).T
        name = labels.get(arm)
        if name is None and arm.startswith("ppo_late"):
            name = f"PPO alone from decision {arm[8:]}"
        elif name is None and arm.startswith("ppo_twist"):
            name = f"PPO, twist noise log std {arm[9:]}"
        elif name is None:
            name = f"striker + PPO finisher (line {arm[5:]} deg)"
        ax.bar(x, rate, width, yerr=[rate - lo, hi - rate], capsize=3, label=name)
    ax.set_xticks(np.arange(len(rows)))
    ax.set_xticklabels(
        [f'"{r["eval_start"]}" ({r["episodes"]}, {r["time_limit_s"]:g} s)' for r in rows]
    )
    ax.set_ylabel("goals / starts (95 % interval)")
    ax.set_ylim(0, 1.25)  # room for the legend above the bars
    ax.set_yticks(np.linspace(0, 1, 6))
    ax.legend(fontsize=8, ncol=2, loc="upper center")
    e = result["env"]
    ax.set_title(f"Shoot-v0 from the same starts: obs {e['obs']}, stack {e['stack']}", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot(
    rows: list[dict],
    kinds,
    path: Path,
    window: int = 100,
    scripted: dict[str, float] | None = None,
) -> None:
    """Success rate and mean return per start kind, each over the last ``window`` episodes of
    that kind (weighted by the rollouts' episode counts), against the decisions; dashed: the
    curriculum moves on; dotted, once evaluated: the scripted striker's success rate from the
    evaluation's starts of that kind (``scripted``)."""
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
            (line,) = ax.plot(s, ok, label=f"{k} starts")
            bx.plot(s, ret, label=f"{k} starts")
            if scripted and k in scripted:
                ax.axhline(
                    scripted[k], color=line.get_color(), lw=1.0, ls=":", label=f"{k}: scripted"
                )
    staged = False
    for r0, r1 in itertools.pairwise(rows):
        if r1["stage"] != r0["stage"]:
            staged = True
            for a in (ax, bx):
                a.axvline(r1["steps"], color="grey", lw=0.8, ls="--")
    ax.set_ylabel(f"success rate (last {window})")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=8)
    bx.set_ylabel(f"mean return (last {window})")
    bx.set_xlabel("PPO decisions" + (" (dashed: the curriculum moves on)" if staged else ""))
    ax.set_title(f"PPO on omnisoccer/Shoot-v0, starts {' / '.join(kinds)}")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


if __name__ == "__main__":
    main()
