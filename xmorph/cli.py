"""The `xmorph` command line: train, evaluate, demos, morphologies, mazes.

Bad input (an unknown name, a malformed YAML, an MJCF that does not compile, a dataset that does not fit) gets
one line on stderr and exit code 2, never a traceback.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import sys
from pathlib import Path
from typing import Any

import numpy as np
import torch
import yaml

import xmorph
from xmorph.assets import EXPERTS_DIR
from xmorph.config import list_presets, merge, parse_assignments, parse_overrides
from xmorph.controller import ControllerConfig, GoalController, path_following, reach_accuracy, ship
from xmorph.demos import collect_demonstrations, save_minari
from xmorph.errors import XmorphError
from xmorph.evaluate import evaluate_policy, plot_trajectories
from xmorph.experts import make_expert
from xmorph.experts.trained import evaluate_expert, expert_info, load_expert_policy, resume_settings, train_expert
from xmorph.maze import get_maze, load_maze_dir
from xmorph.methods import METHODS, check_fields, for_method, method_class
from xmorph.morphology import get_morphology, load_morphology_dir
from xmorph.rl.algorithm import TrainingDiverged
from xmorph.rl.policy import Actor, load_policy, load_policy_module, saved_config
from xmorph.runs import Run, default_run_name, latest_checkpoint
from xmorph.suite import experiment_names, load_experiment, run_experiment, select_grid, select_groups
from xmorph.video import check_video_path, record_video

RUNS_DIR = "runs"


class _DefaultsShown(argparse.ArgumentDefaultsHelpFormatter):
    """Every option's default in --help, except where there is none to show (None, a switch that is off)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.default in (None, False) or action.default == []:
            return action.help or ""
        return super()._get_help_string(action)


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="xmorph", description="Cross-morphology imitation learning (SAIL).")
    parser.add_argument("--version", action="version", version=f"xmorph {xmorph.__version__}")
    parser.add_argument("--morphology-dir", action="append", default=[], metavar="DIR",
                        help="also load morphology YAMLs from DIR (repeatable; or set $XMORPH_MORPHOLOGY_PATH)")
    parser.add_argument("--maze-dir", action="append", default=[], metavar="DIR",
                        help="also load maze YAMLs from DIR (repeatable; or set $XMORPH_MAZE_PATH)")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    p = sub.add_parser("train", help="train an imitator from an expert's demonstrations (SAIL by default)",
                       formatter_class=_DefaultsShown)
    p.add_argument("--method", choices=sorted(m for m in METHODS if m != "controller"), default="sail",
                   help="the method (ppo: plain PPO on the maze's dense reward, for --imitator)")
    p.add_argument("--expert", default="point", help="the demonstrating morphology")
    p.add_argument("--imitator", default="ant", help="the imitating morphology")
    p.add_argument("--maze", default="umaze", help="maze name, or 'none' for the imitator's standard task")
    p.add_argument("--demos", default=None, help="a Minari dataset (folder or id); without it, demonstrations "
                                                  "are generated")
    p.add_argument("--num-demos", type=int, default=None,
                   help="scripted demonstrations to generate (the config's: 50)")
    p.add_argument("--seed", type=int, default=0, help="seeds everything: data, networks, every iteration")
    p.add_argument("--iterations", type=int, default=None,
                   help="PPO iterations of steps_per_iteration env steps (the config's: 100 for SAIL)")
    p.add_argument("--config", default="auto", metavar="PRESET",
                   help=f"SAIL's preset ({', '.join(list_presets())}; auto: picked from the pair)")
    p.add_argument("--name", default=None, help="run folder name under --runs-dir (without it, one is made up "
                                                "from the method, the bodies and the time)")
    p.add_argument("--runs-dir", default=RUNS_DIR, help="where run folders are made")
    p.add_argument("--resume", metavar="RUN", default=None, help="continue a killed run from its last checkpoint")
    p.add_argument("--threads", type=int, default=None,
                   help="torch CPU threads (default 1; 0: torch's choice, one per core)")
    p.add_argument("--controller", default=None,
                   help="SAIL across bodies: the imitator's goal-conditioned controller (without it, the one "
                        "shipped with the body; if none is, one is trained first)")
    p.add_argument("--controller-steps", type=int, default=None,
                   help="env steps for training a controller when none is shipped (the config's: 2M)")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="any config field, e.g. --set beta=0.01 or --set ppo.target_kl=0.02 (repeatable; YAML "
                        "values)")
    g = p.add_argument_group("SAIL's ablations (paper Table 3 and Figure 4)")
    g.add_argument("--predictor", choices=["vae", "mlp"], default=None,
                   help="state predictor (without it, the preset's)")
    g.add_argument("--beta", type=float, default=None, help="beta of the beta-VAE")
    g.add_argument("--sigma", type=float, default=None, help="std of the action prior")
    g.add_argument("--kl-coef", type=float, default=None, help="lambda, weight of the KL prior")
    g.add_argument("--lookahead", type=int, default=None, help="predict k steps ahead")
    g.add_argument("--no-wasserstein", action="store_true", help="no Wasserstein reward")
    g.add_argument("--no-kl", action="store_true", help="no KL prior in the PPO objective")
    g.add_argument("--policy", choices=["auto", "mlp", "subgoal"], default=None,
                   help="the paper's MLP pre-trained onto the prior, or the controller steered at the subgoals")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("evaluate", help="success rate of a run, a checkpoint or a scripted policy")
    p.add_argument("policy", metavar="RUN_OR_POLICY",
                   help="a run folder, a checkpoint (.pt), 'expert:point', 'random', or a Stable-Baselines3 "
                        "model (.zip, scored by its return on the body's standard task)")
    p.add_argument("--morphology", default=None, help="the body (default: the run's imitator, or point)")
    p.add_argument("--maze", default=None, help="the maze (default: the run's maze, or umaze)")
    p.add_argument("--episodes", type=int, default=100, help="evaluation episodes")
    p.add_argument("--seed", type=int, default=10_000, help="first evaluation seed")
    p.add_argument("--out", default=None, help="output folder (default: the run folder, or runs/eval-...)")
    p.add_argument("--video", default=None, metavar="FILE",
                   help="also render episodes from above to FILE (.mp4 or .gif; needs MUJOCO_GL=egl without a "
                        "display)")
    p.add_argument("--video-episodes", type=int, default=1, metavar="N",
                   help="episodes in the video, the first N evaluation seeds")
    p.add_argument("--video-every", type=int, default=2, metavar="STEPS",
                   help="one frame every STEPS env steps")
    p.add_argument("--video-size", type=int, default=480, metavar="PIXELS",
                   help="the frames' width and height")
    p.set_defaults(func=cmd_evaluate)

    p = sub.add_parser("demos", help="record expert demonstrations as a Minari dataset")
    p.add_argument("--expert", default="point", help="the scripted expert / its morphology")
    p.add_argument("--maze", default="umaze", help="the maze the demonstrations cross")
    p.add_argument("-n", "--episodes", type=int, default=50, help="successful episodes to record")
    p.add_argument("--out", required=True, help="folder to write the Minari dataset into")
    p.add_argument("--noise", type=float, default=0.1, help="std of Gaussian action noise")
    p.add_argument("--seed", type=int, default=0, help="seeds the episodes (episode k: seed + k)")
    p.add_argument("--dataset-id", default=None, help="Minari id (default: xmorph/<expert>-<maze>-v0)")
    p.add_argument("--expert-policy", default=None, metavar="ZIP",
                   help="a trained expert (`xmorph expert train`) on the standard task of --expert's body, "
                        "instead of the scripted maze expert; --maze is then ignored")
    p.set_defaults(func=cmd_demos)

    p = sub.add_parser("expert", help="an expert for a body's standard Gymnasium task (Stable-Baselines3)")
    s = p.add_subparsers(dest="action", required=True, metavar="ACTION")
    t = s.add_parser("train", help="train it and write expert.zip and expert.json (its measured return)")
    t.add_argument("--morphology", default=None,
                   help="the body, whose morphology names its task (e.g. ant); not with --resume")
    t.add_argument("--algo", choices=["sac", "ppo"], default="sac", help="the Stable-Baselines3 algorithm")
    t.add_argument("--steps", type=int, default=None, help="env steps in all (default: 1M; with --resume, the run's)")
    t.add_argument("--seed", type=int, default=0, help="seeds the algorithm and its env")
    t.add_argument("--out", default=None, help="folder (default: experts/<morphology>)")
    t.add_argument("--threads", type=int, default=None)
    t.add_argument("--checkpoint-every", type=int, default=50_000, metavar="STEPS",
                   help="write a checkpoint to <out>/training/ this often (0: never)")
    t.add_argument("--resume", metavar="DIR", default=None,
                   help="continue the expert run killed in DIR (its --out), with its own settings; --steps may "
                        "extend it")
    t.add_argument("--normalize-observations", action="store_true",
                   help="train on observations normalised by running statistics (SB3 VecNormalize), saved "
                        "beside expert.zip and applied whenever the expert acts")
    t.add_argument("--normalize-rewards", action="store_true",
                   help="train on rewards scaled by a running estimate of the return's spread (SB3 VecNormalize, "
                        "as RL Zoo's MuJoCo settings); training only")
    t.add_argument("--init-from", default=None, metavar="ZIP",
                   help="continue training this finished expert (same body, algorithm, seed and --set) "
                        "to --steps in all, when its checkpoint in training/ is gone")
    t.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="a keyword of the SB3 algorithm, e.g. --set gamma=0.9999 (repeatable; values are YAML)")
    p.set_defaults(func=cmd_expert)

    p = sub.add_parser("suite", help="an experiment: its cells as Ray tasks (local, or a cluster with --address), "
                                     "then its table")
    p.add_argument("experiment", metavar="EXPERIMENT",
                   help=f"a shipped experiment ({', '.join(experiment_names())}) or an experiment YAML (methods, "
                        "imitators, mazes, seeds, steps, set, grid, groups: see docs/guide.md)")
    p.add_argument("--out", default=None, help="suite folder, resumed if it exists (default: runs/suite-<name>)")
    p.add_argument("--experts-dir", default=str(EXPERTS_DIR),
                   help="holds <body>/expert.zip for `demos: expert` (xmorph expert train); by default those "
                        "xmorph ships")
    p.add_argument("--imitators", nargs="+", default=None,
                   help="replace the experiment's; with `demos: expert`, any body built on a standard one (`base: "
                        "ant`, e.g. from --morphology-dir), taught by that body's expert")
    p.add_argument("--methods", nargs="+", default=None, help="replace the experiment's")
    p.add_argument("--mazes", nargs="+", default=None, help="replace the experiment's")
    p.add_argument("--seeds", type=int, nargs="+", default=None, help="replace the experiment's")
    budget = p.add_mutually_exclusive_group()
    budget.add_argument("--steps", type=int, default=None, help="env steps per cell (replace the experiment's)")
    budget.add_argument("--iterations", type=int, default=None, help="PPO iterations per cell (instead of steps)")
    p.add_argument("--steps-per-iteration", type=int, default=None)
    p.add_argument("--num-demos", type=int, default=None)
    p.add_argument("--eval-episodes", type=int, default=None)
    p.add_argument("--groups", nargs="+", default=None, metavar="LABEL",
                   help="only the experiment's groups with these labels (e.g. one ablation table)")
    p.add_argument("--grid", action="append", default=[], metavar="FIELD=VALUES",
                   help="replace a grid's values for this field, e.g. --groups table3 --grid beta=0.1 or "
                        "--grid 'beta=[0.1, 0.01]' (repeatable; values are YAML)")
    p.add_argument("--address", default=None, help="a Ray cluster (default: a local Ray instance)")
    p.add_argument("--num-cpus", type=int, default=None,
                   help="cells run at once on the local Ray instance (default: every core)")
    p.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="a config field for every cell, e.g. --set kl_coef=0.5 or --set ppo.target_kl=0.03 "
                        "(repeatable; values are YAML)")
    p.set_defaults(func=cmd_suite)

    p = sub.add_parser("controller", help="a body's goal-conditioned controller (subgoal reaching)")
    s = p.add_subparsers(dest="action", required=True, metavar="ACTION")
    t = s.add_parser("train", help="train it by PPO in the open arena (or a maze with walls, --maze)")
    t.add_argument("--morphology", default="ant", help="the body")
    t.add_argument("--maze", default="arena",
                   help="where subgoals are drawn (in line of sight, on free floor)")
    t.add_argument("--steps", type=int, default=2_000_000, help="env steps")
    t.add_argument("--seed", type=int, default=0, help="seeds everything")
    t.add_argument("--name", default=None, help="run folder name under --runs-dir")
    t.add_argument("--runs-dir", default=RUNS_DIR, help="where the run folder is made")
    t.add_argument("--resume", metavar="RUN", default=None)
    t.add_argument("--threads", type=int, default=None)
    t.add_argument("--init-from", default=None, metavar="CHECKPOINT",
                   help="start from an earlier controller (a run checkpoint or controller.pt) instead of scratch")
    t.add_argument("--subgoal-min", type=float, default=0.25, help="nearest subgoal, cells")
    t.add_argument("--subgoal-max", type=float, default=1.0, help="farthest subgoal, cells")
    t.add_argument("--min-log-std", type=float, default=None, help="floor of the policy's log-std")
    t.add_argument("--reach-radius", type=float, default=0.15,
                   help="a subgoal counts as reached within this many cells")
    t.add_argument("--ctrl-cost", type=float, default=0.01,
                   help="reward's control cost per step, times |a|^2")
    t.add_argument("--flip-penalty", type=float, default=2.0,
                   help="reward's penalty when the body flips, which also ends the episode")
    t.add_argument("--task", choices=("reach", "path"), default="reach",
                   help="reach: subgoals to reach, one after another; path: a subgoal kept ahead along a path "
                        "with turns, as SAIL's subgoals are")
    t.add_argument("--set", action="append", default=[], metavar="FIELD=VALUE",
                   help="any other config field, e.g. --set ppo.target_kl=0.02 (repeatable; values are YAML)")
    e = s.add_parser("evaluate", help="reach accuracy of a controller (run folder or .pt)")
    e.add_argument("path")
    e.add_argument("--episodes", type=int, default=100, help="episodes (or walks, with --walks)")
    e.add_argument("--distance", type=float, default=1.0, help="subgoal distance in cells")
    e.add_argument("--walks", action="store_true",
                   help="measure path following instead: --episodes walks of --steps steps along random paths, "
                        "the subgoal 0.45 cells ahead (as SAIL's are); fall rate and speed")
    e.add_argument("--steps", type=int, default=600, help="steps per walk")
    e.add_argument("--maze", default=None, help="where to measure (default: the run's maze, or the open arena)")
    e.add_argument("--gain", type=float, default=None,
                   help="measure (and ship) the controller acting at this gain on its actions (default: its own)")
    e.add_argument("--ship", metavar="FOLDER", default=None,
                   help="also write controller.pt and controller.json (with the measured accuracy) to FOLDER")
    p.set_defaults(func=cmd_controller)

    for kind in ("morphologies", "mazes"):
        p = sub.add_parser(kind, help=f"list or show registered {kind}")
        s = p.add_subparsers(dest="action", required=True, metavar="ACTION")
        s.add_parser("list", help=f"list registered {kind}")
        show = s.add_parser("show", help="show one in full")
        show.add_argument("name")
        p.set_defaults(func=cmd_morphologies if kind == "morphologies" else cmd_mazes)
    _show_defaults(parser)
    return parser


def _show_defaults(parser: argparse.ArgumentParser) -> None:
    """Every command's --help shows its options' defaults."""
    parser.formatter_class = _DefaultsShown
    for action in parser._actions:  # argparse keeps its subcommands here, and nowhere public
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _show_defaults(sub)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)

    try:
        _load_user_dirs(args)
        return int(args.func(args) or 0)
    except XmorphError as exc:
        print(f"xmorph: error: {exc}", file=sys.stderr)
        return 2
    except TrainingDiverged as exc:
        print(f"xmorph: training stopped: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("xmorph: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # the reader went away (`xmorph morphologies list | head`): stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())  # so that the exit's flush does not raise
        return 141


def _load_user_dirs(args: argparse.Namespace) -> None:
    for d in args.morphology_dir:
        load_morphology_dir(d)
    for d in args.maze_dir:
        load_maze_dir(d)


# ---- commands --------------------------------------------------------------------------------------------------


def _maze_settings(cfg) -> str:
    """What the maze's YAML changes in the run's preset, as the train command says it."""
    settings = get_maze(cfg.maze).preset_settings(cfg.preset, cfg.imitator) if getattr(cfg, "maze", None) else {}
    return f"; the maze sets {', '.join(f'{k}={v}' for k, v in settings.items())}" if settings else ""


def cmd_train(args: argparse.Namespace) -> int:
    cls = method_class(args.method)
    if args.resume:
        model = cls().learn(run_dir=args.resume, resume=True)
        print(f"run {args.resume}: {_final_line(model.run.metrics()[-1])}")
        return 0
    model = cls(train_fields(args))
    cfg = model.config
    run_dir = Path(args.runs_dir) / (args.name or default_run_name(*model.run_name_parts()))
    print(f"training {args.method}: {args.expert} -> {args.imitator} in {args.maze}"
          + (f" (preset {cfg.preset}{_maze_settings(cfg)})" if hasattr(cfg, "preset") else "")
          + f"; run folder {run_dir}")
    model.learn(run_dir=run_dir)
    print(f"run {run_dir}: {_final_line(model.run.metrics()[-1])}")
    print(f"evaluate it with: xmorph evaluate {run_dir} --episodes 100")
    print(f"its curves: tensorboard --logdir {Path(run_dir) / 'tb'}")
    return 0


def train_fields(args: argparse.Namespace) -> dict[str, Any]:
    """The config fields an `xmorph train` command line sets (flags, then --set), for `args.method`."""
    maze = None if args.maze.lower() == "none" else args.maze
    get_morphology(args.expert)
    get_morphology(args.imitator)
    if maze is not None:
        get_maze(maze)
    if args.method == "ppo":
        fields: dict[str, Any] = {"morphology": args.imitator, "maze": maze}
    else:
        fields = {"expert": args.expert, "imitator": args.imitator, "maze": maze, "demos": args.demos}
    flags = {"seed": args.seed, "num_demos": args.num_demos, "iterations": args.iterations,
             "torch_threads": args.threads}
    if args.method == "sail":
        flags.update(preset=args.config, controller=args.controller, controller_steps=args.controller_steps,
                     predictor=args.predictor, beta=args.beta, sigma=args.sigma, kl_coef=args.kl_coef,
                     lookahead=args.lookahead, policy=args.policy,
                     use_wasserstein=False if args.no_wasserstein else None, use_kl=False if args.no_kl else None)
    elif args.controller or args.config != "auto" or args.no_wasserstein or args.no_kl or any(
            v is not None for v in (args.predictor, args.beta, args.sigma, args.kl_coef, args.lookahead)):
        raise XmorphError(f"--config, --controller and the ablation flags are SAIL's, not {args.method}'s "
                          "(use --set for its own fields)")
    fields.update({k: v for k, v in flags.items() if v is not None})
    if args.method == "sail" and args.lookahead is not None:  # a fixed lookahead, not one chosen from distance
        fields["subgoal_cells"] = None
    fields = for_method(args.method, fields)  # e.g. BC has no iterations
    overrides = parse_overrides(args.set)
    check_fields(overrides, [args.method])
    return merge(fields, overrides)


def _final_line(metrics: dict[str, Any]) -> str:
    success = metrics.get("eval/success_rate")
    return (f"iteration {metrics.get('step')}, {metrics.get('env_steps')} env steps"
            + (f", success {success:.2f}" if success is not None else ""))


def cmd_demos(args: argparse.Namespace) -> int:
    if args.episodes < 1:
        raise XmorphError("-n must be at least 1")
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise XmorphError(f"--out {out} is a file, not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise XmorphError(f"--out {out}: cannot create it ({exc.strerror})") from None
    if args.expert_policy:
        env = xmorph.make_task_env(args.expert)
        expert = load_expert_policy(args.expert_policy)
        demos = collect_demonstrations(env, expert, args.episodes, seed=args.seed, only_successful=False)
        where, what = env.spec.id, f"trained expert {args.expert_policy}"
    else:
        env = xmorph.make_maze_env(args.expert, args.maze)
        expert = make_expert(args.expert, env, noise=args.noise, seed=args.seed)
        demos = collect_demonstrations(env, expert, args.episodes, seed=args.seed)
        where, what = args.maze, f"scripted {args.expert} demonstrations, action noise {args.noise}"
    dataset_id = args.dataset_id or f"xmorph/{args.expert}-{where.replace('-', '').lower()}-v0"
    folder = save_minari(demos, dataset_id, env, args.out,
                         description=f"{args.episodes} episodes in {where}: {what}, seeds from {args.seed}")
    lengths = [len(d) for d in demos]
    stats = {"dataset_id": dataset_id, "path": str(folder), "expert": args.expert, "task": where,
             "expert_policy": args.expert_policy, "mean_return": float(np.mean([d.rewards.sum() for d in demos])),
             "episodes": len(demos), "noise": args.noise, "seed": args.seed,
             "mean_length": sum(lengths) / len(lengths), "steps": sum(lengths)}
    (folder / "xmorph_demos.yaml").write_text(yaml.safe_dump(stats, sort_keys=False))
    print(f"wrote {len(demos)} demonstrations ({stats['steps']} steps, mean length {stats['mean_length']:.1f}) "
          f"to {folder} as Minari dataset {dataset_id!r}")
    env.close()
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    if args.episodes < 1:
        raise XmorphError("--episodes must be at least 1")
    if args.video:
        check_video_path(args.video)  # before the episodes, not after
    if Path(args.policy).suffix == ".zip":
        if args.video:
            raise XmorphError("--video shows maze episodes; a Stable-Baselines3 model runs its standard task")
        return _evaluate_sb3_model(args)
    run_dir = Path(args.policy) if Path(args.policy).is_dir() else None
    run_config: dict[str, Any] = {}
    if run_dir is not None and (run_dir / "config.yaml").is_file():
        run_config = yaml.safe_load((run_dir / "config.yaml").read_text()) or {}
    trained = run_config or saved_config(args.policy)  # a run folder's, or a model file's (Algorithm.save)
    trained_for = trained.get("imitator") or trained.get("morphology")
    default_body = args.policy.split(":", 1)[1] if args.policy.startswith("expert:") else "point"
    morphology = args.morphology or trained_for or default_body
    maze = args.maze or trained.get("maze") or "umaze"
    env = xmorph.make_maze_env(morphology, maze)
    policy = load_policy(args.policy, env=env, seed=args.seed)
    if isinstance(policy, Actor):
        policy.check_fits(env, morphology, trained_for)
    config = {"command": "evaluate", "policy": args.policy, "morphology": morphology, "maze": maze,
              "episodes": args.episodes, "seed": args.seed}
    if args.out:  # the output folder first: an unwritable one is found before the episodes are run
        out = Run(args.out, config, resume=Path(args.out, "config.yaml").is_file())
    elif run_dir is not None:
        out = Run(run_dir, run_config, resume=True) if run_config else Run(run_dir, config, resume=True)
    else:
        safe = args.policy.replace(":", "-").replace("/", "-")
        out = Run(Path(RUNS_DIR) / default_run_name("eval", safe, morphology, maze), config)
    # a trained network acts on any copy of the env: two run episodes side by side (a scripted expert may not)
    envs = [env, xmorph.make_maze_env(morphology, maze)] if isinstance(policy, Actor) else [env]
    result = evaluate_policy(policy, envs, episodes=args.episodes, seed=args.seed)
    success_radius = env.unwrapped.success_radius
    report = {**config, **result.to_dict()}
    out.write_json("evaluation.json", report)
    if args.out or not run_config:  # a training run's metrics are its iterations'; its evaluation.json has this
        out.log(0, **{f"eval/{k}": v for k, v in result.to_dict().items()
                      if isinstance(v, (int, float)) and v is not None})
    if args.video:
        video = record_video(env, policy, args.video, episodes=args.video_episodes, seed=args.seed,
                             every=args.video_every, size=(args.video_size, args.video_size))
        print(f"wrote {video}")
    picture = plot_trajectories(xmorph.get_maze(maze), result.trajectories, out.path / "trajectories.png",
                                title=f"{Path(args.policy).name}: {morphology} in {maze}, {result.successes}/"
                                      f"{result.episodes} reached the goal (95% CI {result.success_ci95[0]:.2f}-"
                                      f"{result.success_ci95[1]:.2f})", success_radius=success_radius)
    for each in envs:
        each.close()
    out.close()
    print(result.summary())
    print(f"wrote {out.path / 'evaluation.json'} and {picture}")
    return 0


def _evaluate_sb3_model(args: argparse.Namespace) -> int:
    """A Stable-Baselines3 model (an expert.zip, or a user's own) on its body's standard Gymnasium task."""
    body = args.morphology or expert_info(args.policy).get("body")
    if body is None:
        raise XmorphError(f"{args.policy}: no expert.json beside it names the body; pass --morphology BODY")
    if args.maze not in (None, "none"):
        raise XmorphError("a Stable-Baselines3 model is evaluated on its body's standard task, not in a maze")
    get_morphology(body)
    config = {"command": "evaluate", "policy": args.policy, "morphology": body, "maze": None,
              "episodes": args.episodes, "seed": args.seed}
    out = Run(args.out or Path(RUNS_DIR) / default_run_name("eval", Path(args.policy).stem, body), config,
              resume=bool(args.out) and Path(args.out, "config.yaml").is_file())
    result = evaluate_expert(args.policy, body, args.episodes, seed=args.seed)
    out.write_json("evaluation.json", {**config, **result})
    out.close()
    print(f"return {result['mean_return']:.1f} +- {result['std_return']:.1f} over {args.episodes} episodes "
          f"of {get_morphology(body).task}")
    print(f"wrote {out.path / 'evaluation.json'}")
    return 0


def cmd_suite(args: argparse.Namespace) -> int:
    experiment = load_experiment(args.experiment)
    if args.groups:
        experiment = select_groups(experiment, args.groups)
    if args.grid:
        experiment = select_grid(experiment, parse_assignments(args.grid, "--grid"))  # a grid's keys stay dotted
    keys = ("imitators", "methods", "mazes", "seeds", "steps", "iterations", "steps_per_iteration", "num_demos",
            "eval_episodes")
    overrides = {k: getattr(args, k) for k in keys if getattr(args, k) is not None}
    if args.steps is not None or args.iterations is not None:  # the command line's budget replaces either
        experiment = {k: v for k, v in experiment.items() if k not in ("steps", "iterations")}
        experiment["groups"] = [{k: v for k, v in g.items() if k not in ("steps", "iterations")}
                                for g in experiment.get("groups", [])]
    overrides["set"] = parse_overrides(args.set)
    out = Path(args.out or Path(RUNS_DIR) / f"suite-{experiment['name']}")
    summary = run_experiment(experiment, out, args.experts_dir, overrides, args.address, args.num_cpus)
    name = experiment["name"]
    print((out / f"{name}.md").read_text().rstrip())
    print(f"wrote {out / f'{name}.md'} and {name}.json ({len(summary['rows'])} rows, {len(summary['cells'])} cells)")
    return 0


def cmd_expert(args: argparse.Namespace) -> int:
    if args.resume:
        if args.morphology or args.out or args.init_from or args.set:
            raise XmorphError("--resume DIR continues the run in DIR with its own settings: drop --morphology, "
                              "--out, --init-from and --set (only --steps, to extend it)")
        saved = resume_settings(args.resume)
        info = train_expert(saved["body"], saved["algorithm"], args.steps or saved["steps"], saved["seed"],
                            args.resume, threads=args.threads, checkpoint_every=args.checkpoint_every,
                            resume=True, normalize_observations=saved["normalize_observations"],
                            init_from=saved.get("init_from"), normalize_rewards=saved.get("normalize_rewards", False),
                            **saved["algorithm_kwargs"])
        out = Path(args.resume)
    else:
        if not args.morphology:
            raise XmorphError("xmorph expert train needs --morphology BODY (or --resume DIR)")
        xmorph.get_morphology(args.morphology)
        out = Path(args.out or Path("experts") / args.morphology)
        info = train_expert(args.morphology, args.algo, args.steps or 1_000_000, args.seed, out,
                            threads=args.threads, checkpoint_every=args.checkpoint_every,
                            normalize_observations=args.normalize_observations, init_from=args.init_from,
                            normalize_rewards=args.normalize_rewards, **parse_overrides(args.set))
    print(yaml.safe_dump(info["evaluation"], sort_keys=False).rstrip())
    print(f"wrote {out}/expert.zip and expert.json")
    return 0


def cmd_controller(args: argparse.Namespace) -> int:
    if args.action == "train":
        if args.resume:
            GoalController().learn(run_dir=args.resume, resume=True)
            return 0
        xmorph.get_morphology(args.morphology)
        xmorph.get_maze(args.maze)
        if args.init_from and not Path(args.init_from).is_file():
            raise XmorphError(f"--init-from {args.init_from}: no such file")
        cfg = _controller_config(args)
        run_dir = Path(args.runs_dir) / (args.name or default_run_name("controller", args.morphology))
        print(f"training the {args.morphology} controller for {args.steps} steps; run folder {run_dir}")
        GoalController(cfg).learn(run_dir=run_dir)
        print(f"evaluate it with: xmorph controller evaluate {run_dir}")
        return 0
    path = Path(args.path)
    run_dir = path if path.is_dir() else None
    if run_dir is not None:
        path = latest_checkpoint(run_dir)
        if path is None:
            raise XmorphError(f"{run_dir} has no checkpoint")
    policy = load_policy_module(path)
    cfg = (ControllerConfig.from_dict(Run(run_dir, resume=True, tensorboard=False).config, strict=False)
           if run_dir is not None and (run_dir / "config.yaml").is_file() else ControllerConfig())
    if args.gain is not None:
        if args.gain <= 0:
            raise XmorphError(f"--gain {args.gain}: must be positive")
        policy.with_gain(args.gain)
    if args.maze:
        xmorph.get_maze(args.maze)
    where = dataclasses.replace(cfg, maze=args.maze or cfg.maze)
    if args.walks:
        result = path_following(policy, where, episodes=args.episodes, steps=args.steps)
        measured = f"--walks --steps {args.steps}"
    else:
        result = reach_accuracy(policy, where, episodes=args.episodes, distance=args.distance)
        measured = f"--distance {args.distance}"
    print(yaml.safe_dump(result, sort_keys=False).rstrip())
    if args.ship:
        blob = torch.load(path, map_location="cpu", weights_only=False)
        result["measured_by"] = (f"xmorph controller evaluate {args.path} --episodes {args.episodes} {measured}"
                                 + (f" --maze {args.maze}" if args.maze else "")
                                 + (f" --gain {args.gain}" if args.gain is not None else ""))
        info = {"path_following" if args.walks else "reach_accuracy": result,
                "trained_env_steps": blob.get("env_steps"), "source": str(path), "made_by": _controller_command(cfg),
                "action_gain": policy.action_gain}
        if run_dir is not None:
            rows = Run(run_dir, resume=True, tensorboard=False).metrics()
            info["train_seconds"] = float(sum(row.get("iteration_seconds", 0.0) for row in rows))
        out = ship(policy, cfg, args.ship, info)
        print(f"wrote {out} and {Path(args.ship) / 'controller.json'}")
    return 0


def _controller_config(args: argparse.Namespace) -> ControllerConfig:
    """The ControllerConfig an `xmorph controller train` command line asks for (`--steps` env steps in all)."""
    fields = {name: getattr(args, name) for name in _CONTROLLER_FLAGS}
    if args.threads is not None:
        fields["torch_threads"] = args.threads
    cfg = ControllerConfig.from_dict(merge(fields, parse_overrides(args.set)))
    return cfg.replace(iterations=max(1, args.steps // cfg.steps_per_iteration))


_CONTROLLER_FLAGS = ("morphology", "seed", "maze", "task", "init_from", "subgoal_min", "subgoal_max",
                     "min_log_std", "reach_radius", "ctrl_cost", "flip_penalty")


def _controller_command(cfg) -> str:
    """The `xmorph controller train` command line that reproduces a controller config: a flag for each field
    off its default that has one, ``--set`` for the rest (PPO settings included)."""
    default = ControllerConfig()
    cmd = (f"xmorph controller train --morphology {cfg.morphology} --steps {cfg.iterations * cfg.steps_per_iteration}"
           f" --seed {cfg.seed}")
    for name in _CONTROLLER_FLAGS[2:]:  # morphology and seed are always given
        if getattr(cfg, name) != getattr(default, name):
            cmd += f" --{name.replace('_', '-')} {getattr(cfg, name)}"
    for field in dataclasses.fields(cfg):
        if field.name in _CONTROLLER_FLAGS or field.name in ("torch_threads", "ppo", "iterations"):
            continue
        if getattr(cfg, field.name) != getattr(default, field.name):
            cmd += f" --set {field.name}={getattr(cfg, field.name)}"
    for field in dataclasses.fields(cfg.ppo):
        if getattr(cfg.ppo, field.name) != getattr(default.ppo, field.name):
            cmd += f" --set ppo.{field.name}={getattr(cfg.ppo, field.name)}"
    return cmd


def cmd_morphologies(args: argparse.Namespace) -> int:
    if args.action == "list":
        for name in xmorph.list_morphologies():
            m = xmorph.get_morphology(name)
            print(f"{name:<16} {m.description}")
    else:
        print(yaml.safe_dump(xmorph.get_morphology(args.name).summary(), sort_keys=False).rstrip())
    return 0


def cmd_mazes(args: argparse.Namespace) -> int:
    if args.action == "list":
        for name in xmorph.list_mazes():
            z = xmorph.get_maze(name)
            print(f"{name:<10} {z.shape[0]}x{z.shape[1]}  {z.description}")
    else:
        summary = xmorph.get_maze(args.name).summary()
        grid = summary.pop("map")
        print(yaml.safe_dump(summary, sort_keys=False).rstrip())
        print("map: |\n" + "\n".join("  " + row for row in grid.splitlines()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
