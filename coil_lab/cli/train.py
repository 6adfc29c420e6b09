"""``python main.py train``: Behavioral Cloning (``--method bc``), PPO (``ppo``) or COIL (``coil``)."""

from __future__ import annotations

import errno
import shlex
import sys

from coil_lab.agents.hyperparams import ALGOS, PRESETS
from coil_lab.agents.modelfile import ModelFileError
from coil_lab.agents.train_config import DEFAULTS, OFF_POLICY_CHECKPOINT_EVERY
from coil_lab.agents.training import train
from coil_lab.cli.args import check_train_args, config_from_args
from coil_lab.errors import UserError
from coil_lab.guides import DEFAULT_GUIDE
from coil_lab.tracks import TrackError


def register(sub) -> None:
    p = sub.add_parser("train", help="train a driver: bc (Random Forest), ppo (RL), coil (PPO with guides), or "
                                     "another way to use a guide: bc-ppo, jsrl, residual, dagger")
    p.add_argument("--method", required=True, choices=["bc", "ppo", "coil", "bc-ppo", "jsrl", "residual", "dagger"],
                   help="bc-ppo: PPO's actor pre-trained on the guide's demonstrations; jsrl: the guide drives the "
                        "start of each episode, less as the agent improves; residual: the guide's action + a "
                        "learned correction; dagger: the Random Forest retrained on the learner's states, labelled "
                        "by the guide (the guide: the first of --guides, default centre)")
    p.add_argument("-o", "--output", required=True,
                   help="model path without extension: models/coil -> models/coil.zip + .json (+ models/coil.run/)")
    g = p.add_argument_group("bc")
    g.add_argument("--demos", help="demonstrations .npz from `demos` (bc)")
    g.add_argument("--trees", type=int, default=25, help="Random Forest trees (default 25)")
    g.add_argument("--min-samples-leaf", type=int, default=10, help="(default 10: a model of about 1.5 MB)")
    g.add_argument("--test-fraction", type=float, default=0.2, help="pairs held out for the MSE (default 0.2)")
    d = DEFAULTS  # one set of defaults: TrainConfig's, shared with the Python API and the run folder
    g = p.add_argument_group("ppo / coil")
    g.add_argument("--guides", default=None, help="comma-separated guide specs for coil (default centre)")
    g.add_argument("--steps", type=int, default=d.steps, help=f"(default {d.steps})")
    g.add_argument("--seed", type=int, default=d.seed)
    g.add_argument("--n-envs", type=int, default=d.n_envs, help=f"parallel environments (default {d.n_envs})")
    g.add_argument("--preset", default=d.preset, choices=list(PRESETS))
    g.add_argument("--algo", default=d.algo, choices=list(ALGOS),
                   help="SB3 algorithm (default ppo; dqn gets 9 discrete steering angles)")
    g.add_argument("--tracks", default=d.tracks, help="training tracks (default the training tracks)")
    g.add_argument("--eval-tracks", default=d.eval_tracks,
                   help="tracks each new best checkpoint is driven on (default test; 'none' to skip)")
    g.add_argument("--checkpoint-every", type=int, default=d.checkpoint_every,
                   help="steps between resumable checkpoints, at rollout boundaries (default 0: every rollout; "
                        f"sac, td3 and dqn every {OFF_POLICY_CHECKPOINT_EVERY:,} steps)")
    g.add_argument("--best-window", type=int, default=d.best_window,
                   help=f"best checkpoint = highest mean reward of the last N training episodes (default {d.best_window})")
    g.add_argument("--stop-when-solved", action="store_true",
                   help="stop once the best checkpoint completes the laps of every eval track")
    g.add_argument("--resume", action="store_true",
                   help="continue the run in OUTPUT.run/ from its last checkpoint, exactly (same settings)")
    g.add_argument("--vec", default=d.vec, choices=["auto", "dummy", "subproc"])
    g.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="override one hyperparameter, e.g. --set learning_rate=1e-4 --set log_std_init=-1")
    g.add_argument("--no-progress", action="store_true")
    p.set_defaults(func=cmd_train)


def disk_error(exc: OSError, output) -> str:
    """One line for an OS error while a run writes its files (a full disk above all)."""
    where = f" writing {exc.filename}" if getattr(exc, "filename", None) else ""
    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        return (f"no space left on the device{where}; the run's files up to its last checkpoint are intact: "
                f"free some space and continue with --resume")
    return f"cannot write the run {output}{where}: {exc.strerror or exc}"


def cmd_train(args) -> int:
    check_train_args(args)  # ranges, --set keys and values, writable outputs: before anything runs
    command = "python main.py " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    if args.method == "bc":
        return _train_bc(args, command)
    if args.method == "dagger":
        return _train_dagger(args, command)
    if args.demos:
        raise UserError("--demos is for --method bc")
    try:
        config = config_from_args(args)
        result = train(config, args.output, args.resume, progress=not args.no_progress, command=command)
    except (ValueError, FileNotFoundError, FileExistsError, TrackError, ModelFileError) as exc:
        raise UserError(str(exc)) from None
    except OSError as exc:
        raise UserError(disk_error(exc, args.output)) from None
    if not result.interrupted and args.no_progress:
        print(f"trained {result.steps} steps in {result.wall_s / 60:.1f} min; best average episode reward "
              f"{result.best_reward:.1f} at step {result.best_step}; model {result.model_path}")
    if result.solved:
        print(f"solved: the best checkpoint completed every eval track at step {result.solved['step']} "
              f"({result.solved['wall_s'] / 60:.1f} min)")
    elif args.eval_tracks not in ("none", ""):
        print("not solved: no best checkpoint completed every eval track")
    if result.interrupted:
        print(f"{result.interrupted}: stopped; the checkpoint at step {result.steps} "
              f"({result.run_dir}/checkpoints/last.zip) is kept; resume with the same command and --resume",
              file=sys.stderr)
        return 130 if result.interrupted == "SIGINT" else 143
    return 0


def _train_bc(args, command) -> int:
    from coil_lab.agents.bc import train_bc  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    if not args.demos:
        raise UserError("--method bc needs --demos FILE.npz (record one with `python main.py demos`)")
    try:
        r = train_bc(args.demos, args.output, n_estimators=args.trees, min_samples_leaf=args.min_samples_leaf,
                     test_fraction=args.test_fraction, seed=args.seed, command=command)
    except (ValueError, ModelFileError) as exc:
        raise UserError(str(exc)) from None
    print(f"Random Forest ({args.trees} trees) on {r.pairs} pairs ({r.train_pairs} train / {r.test_pairs} held out)")
    print(f"held-out MSE {r.mse_test:.6f} (normalised action units; {r.mse_test_deg:.3f} deg²), "
          f"train MSE {r.mse_train:.6f}, predicting 0 would give {r.mse_zero:.6f}")
    print(f"model {r.model_path}")
    return 0


def _train_dagger(args, command) -> int:
    from coil_lab.agents.dagger import train_dagger  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    guide = (args.guides or DEFAULT_GUIDE).split(",")[0].strip() or DEFAULT_GUIDE
    try:
        r = train_dagger(guide=guide, tracks=args.tracks, steps=args.steps, seed=args.seed, out=args.output,
                         command=command)
    except (ValueError, ModelFileError, TrackError) as exc:
        raise UserError(str(exc)) from None
    print(f"DAgger with guide {guide}: {len(r.iterations)} iterations after BC, {r.steps} steps, {r.pairs} labelled "
          f"states; held-out MSE {r.mse_test:.6f}; "
          + (f"first forest-driven episode with every lap at step {r.first_success_step}"
             if r.first_success_step else "no forest-driven episode completed its laps")
          + f"; model {r.model_path}")
    return 0
