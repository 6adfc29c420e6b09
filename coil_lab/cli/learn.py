"""``python main.py learn``: watch RL and COIL learn, side by side, live (the app's *Learn* mode).

    python main.py learn                                    # COIL and PPO, fast preset, 100,000 steps each
    python main.py learn --methods coil,ppo --steps 200000 --seed 3
    python main.py learn --methods coil --guides bc:runs/me.skops   # COIL with your own clone as its guide
    python main.py learn --headless                         # no window: the learners' progress on the terminal

Each method is a learner: ``train --method M --steps S --seed N -o OUT/M`` with the same settings, in its own
process (:mod:`coil_lab.agents.learner`); its run folder and final model are those ``train`` writes.
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from coil_lab.agents.training import DEFAULTS, PRESETS, normalise
from coil_lab.app.options import add_window_options, window_options
from coil_lab.cli.args import check_output_dir, check_train_args, config_from_args
from coil_lab.errors import UserError

LEARN_METHODS = ("coil", "ppo", "bc-ppo", "jsrl", "residual")


def register(sub) -> None:
    p = sub.add_parser("learn", help="watch RL and COIL learn live, side by side: each trains in its own process "
                                     "while the app drives its newest policy on a test track")
    p.add_argument("--methods", default="coil,ppo",
                   help=f"comma-separated learners, one of {', '.join(LEARN_METHODS)} each (default coil,ppo)")
    p.add_argument("--guides", default=None,
                   help="the guides of the methods that use one (default centre; bc:FILE.skops for a clone)")
    p.add_argument("--preset", default="fast", choices=list(PRESETS), help="(default fast)")
    p.add_argument("--steps", type=int, default=100_000, help="steps each learner trains (default 100,000)")
    p.add_argument("--seed", type=int, default=DEFAULTS.seed)
    p.add_argument("--n-envs", type=int, default=DEFAULTS.n_envs,
                   help=f"environments per learner (default {DEFAULTS.n_envs}, as train)")
    p.add_argument("--tracks", default="train", help="training tracks (default the training tracks)")
    p.add_argument("--eval-tracks", default=DEFAULTS.eval_tracks,
                   help="tracks each new best checkpoint is driven on, as train (default test; 'none' to skip)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="as train's --set")
    p.add_argument("--track", default="lagoon",
                   help="the display track the app drives the learners' policies on (default lagoon: a test "
                        "track they never train on)")
    p.add_argument("--out", default="runs/learn", help="OUT/<method>.zip and OUT/<method>.run/ (default runs/learn)")
    p.add_argument("--quit-when-done", action="store_true", help="close the app when every learner has finished")
    p.add_argument("--headless", action="store_true", help="no window: print each learner's progress")
    p.add_argument("--time-warp", type=float, default=None, help="the display cars' speed (default ×2)")
    p.add_argument("--frames", type=int, default=None, help="quit after this many frames (tests)")
    add_window_options(p)
    p.set_defaults(func=cmd_learn)


def learner_specs(args) -> list[dict]:
    """One spec per method: its name, TrainConfig (as a dict), output and the command it equals; every
    argument checked (as ``train`` checks its own) before anything starts."""
    methods = [m.strip() for m in str(args.methods).split(",") if m.strip()]
    if not methods:
        raise UserError("--methods: name at least one learner, for example --methods coil,ppo")
    bad = [m for m in methods if m not in LEARN_METHODS]
    if bad:
        raise UserError(f"--methods: {bad[0]!r} cannot learn live; choose from {', '.join(LEARN_METHODS)}")
    if len(set(methods)) != len(methods):
        raise UserError(f"--methods {args.methods}: each method once (their run folders would collide)")
    check_output_dir(args.out, "--out")
    specs = []
    for m in methods:
        argv = ["train", "--method", m, "-o", str(Path(args.out) / m), "--steps", str(args.steps),
                "--seed", str(args.seed), "--preset", args.preset, "--tracks", str(args.tracks),
                "--n-envs", str(args.n_envs), "--eval-tracks", str(args.eval_tracks)]
        if m != "ppo" and args.guides is not None:
            argv += ["--guides", args.guides]
        for s in args.set:
            argv += ["--set", s]
        d = DEFAULTS  # train's own defaults for every flag learn does not have
        targs = argparse.Namespace(
            method=m, output=str(Path(args.out) / m), steps=args.steps, seed=args.seed, preset=args.preset,
            tracks=str(args.tracks), n_envs=args.n_envs, eval_tracks=str(args.eval_tracks),
            guides=args.guides if m != "ppo" else None, set=list(args.set), algo=d.algo,
            checkpoint_every=d.checkpoint_every, best_window=d.best_window, stop_when_solved=False, vec=d.vec,
            resume=False, demos=None)
        check_train_args(targs)
        try:
            config = config_from_args(targs)

            normalise(config)  # guides, tracks and hyperparameters checked here, not in the learner
        except (ValueError, FileNotFoundError) as exc:
            raise UserError(f"learner {m}: {exc}") from None
        specs.append({"name": m, "config": config.to_dict(), "out": str(Path(args.out) / m),
                      "command": "python main.py " + " ".join(shlex.quote(a) for a in argv)})
    return specs


def cmd_learn(args) -> int:
    from coil_lab.app.main import NO_DISPLAY, display_problem  # noqa: PLC0415 - start-up: -h builds every subcommand's parser

    specs = learner_specs(args)
    if args.headless:
        from coil_lab.agents.learner import run_headless  # noqa: PLC0415 - heavy: torch, stable_baselines3

        return run_headless(specs)

    why = display_problem()
    if why is not None:
        print(NO_DISPLAY.format(why=why), file=sys.stderr)
        print("Without a display, `python main.py learn --headless` trains the same learners and prints their "
              "progress.", file=sys.stderr)
        return 1
    from coil_lab.app.learn_mode import LearnApp, LearnOptions  # noqa: PLC0415 - heavy: torch, stable_baselines3

    try:
        window = window_options(args.size, args.ui_scale, args.fullscreen)
    except ValueError as exc:
        raise UserError(str(exc)) from None
    options = LearnOptions(specs=specs, track=args.track, quit_when_done=args.quit_when_done,
                           time_warp=args.time_warp, **window)
    try:
        app = LearnApp(options)
    except ValueError as exc:  # a display track that does not load
        raise UserError(str(exc)) from None
    return app.run_loop(args.frames)
