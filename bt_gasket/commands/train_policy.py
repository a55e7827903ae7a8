"""`bt-gasket train-policy DEMOS -o OUT`: train the Diffusion Policy on CPU (extra `learn`)."""

from __future__ import annotations

import argparse


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "train-policy",
        help="train a Diffusion Policy on recorded demonstrations (needs the learn extra)",
        description="Train the CNN Diffusion Policy (Chi et al., 2023) on a LeRobot v3.0 "
        "dataset from `bt-gasket demos`: DDPM with 100 steps, EMA weights, normalisation "
        "from the dataset's stats. Writes OUT/policy.pt, OUT/loss.png, OUT/train_log.jsonl "
        "and a checkpoint; rerunning the same command resumes from it.",
    )
    p.add_argument("demos", nargs="+", help="the dataset folder (or several recorded alike, "
                   "e.g. by parallel `bt-gasket demos` runs over disjoint seeds)")
    p.add_argument("-o", "--out", default="policy", help="output folder (default policy/)")
    p.add_argument("--obs", choices=("image", "lowdim"), default="image",
                   help="image: overhead image + proprioception (default); lowdim: perceived "
                   "gasket keypoints, channel pose and proprioception")
    p.add_argument("--steps", type=int, default=6000, help="optimiser steps (default 6000)")
    p.add_argument("--batch-size", type=int, default=64, help="default 64")
    p.add_argument("--lr", type=float, default=1e-4, help="peak learning rate (default 1e-4)")
    p.add_argument("--down-dims", default="32,64,128",
                   help="U-Net widths, comma-separated (default 32,64,128: 1.2 M parameters)")
    p.add_argument("--encoder-widths", default="16,32,64",
                   help="image encoder's three stage widths (default 16,32,64)")
    p.add_argument("--val-fraction", type=float, default=0.1,
                   help="share of episodes held out for the validation loss (default 0.1)")
    p.add_argument("--eval-every", type=int, default=200, help="validation every N steps")
    p.add_argument("--checkpoint-every", type=int, default=200, help="checkpoint every N steps")
    p.add_argument("--stop-after", type=int, default=None, metavar="N",
                   help="checkpoint and stop after N steps of this call (rerun to go on)")
    p.add_argument("--seed", type=int, default=0, help="default 0")
    p.add_argument("--threads", type=int, default=None, help="torch CPU threads (default: all)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from bt_gasket.errors import ConfigError

    try:
        from bt_gasket.learning.train import TrainConfig, train
    except ImportError as exc:
        raise ConfigError(f"train-policy needs the learn extra ({exc.name} is missing): "
                          "pip install -e '.[learn]'") from None

    dims = _widths("--down-dims", args.down_dims, None)
    encoder = _widths("--encoder-widths", args.encoder_widths, 3)
    if args.steps < 1 or args.batch_size < 1:
        raise ConfigError("--steps and --batch-size must be at least 1")
    if not 0.0 <= args.val_fraction < 1.0:
        raise ConfigError(f"--val-fraction {args.val_fraction}: expected [0, 1)")
    config = TrainConfig(obs=args.obs, steps=args.steps, batch_size=args.batch_size,
                         lr=args.lr, down_dims=dims, encoder_widths=encoder,
                         val_fraction=args.val_fraction,
                         eval_every=args.eval_every, checkpoint_every=args.checkpoint_every,
                         seed=args.seed, threads=args.threads)
    if args.stop_after is not None and args.stop_after < 1:
        raise ConfigError(f"--stop-after {args.stop_after}: must be at least 1")
    report = train(args.demos, args.out, config, progress=not args.quiet,
                   stop_after=args.stop_after)
    val = report["val_loss"]
    shown = f"{val:.4f}" if val is not None else "n/a (one episode)"
    print(f"trained {report['step']} steps in {report['wall_time']:.0f} s: train loss "
          f"{report['train_loss']:.4f}, validation loss {shown}; policy in "
          f"{report['policy']}")
    return 0


def _widths(flag: str, text: str, count: int | None) -> tuple[int, ...]:
    from bt_gasket.errors import ConfigError

    try:
        widths = tuple(int(v) for v in text.split(","))
    except ValueError:
        widths = ()
    if not widths or min(widths) < 8 or any(w % 8 for w in widths) or \
            (count is not None and len(widths) != count):
        raise ConfigError(f"{flag} {text!r}: expected "
                          f"{count or 'some'} multiples of 8 like 32,64,128")
    return widths
