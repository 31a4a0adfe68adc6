"""`qpgesture-models`: one entry point, one subcommand per task.

Adding a subcommand: write a module with

    def register(sub):                      # sub: argparse subparsers action
        p = sub.add_parser("fit-mel-pq", help="...")
        p.add_argument(...)
        p.set_defaults(func=run)            # run(args) -> int | None (exit status)

and add its module name to `COMMAND_MODULES` below. Modules are imported lazily only when
their command runs, except for `register` itself, so keep heavy imports (torch, onnx) inside
`run`, not at module top level, for a fast `--help`.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# module (inside qpgesture_models) -> it defines register(sub). Order is the --help order.
COMMAND_MODULES = [
    "train_vqvae",      # train-vqvae
    "train_phase",      # train-phase
    "export",           # export-vqvae, export-phase
    "plot_phase",       # plot-phase
    "train_motion_ae",  # train-motion-ae, export-motion-encoder (FGD features)
    "plot_eval",        # plot-speed-hist, plot-phase-pca, plot-codes
    # audio quantizers and text encoder:
    "audio_melpq",      # fit-mel-pq
    "audio_oww",        # fit-oww-kmeans
    "vq_wav2vec",       # export-vq-wav2vec
    "text_encoder",     # export-text-encoder
]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="qpgesture-models",
        description="Train and export the QPGesture networks to ONNX with model cards.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for mod in COMMAND_MODULES:
        importlib.import_module(f"qpgesture_models.{mod}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        rc = args.func(args)
    except (OSError, ValueError) as e:
        # Bad input (a missing or malformed file, an unknown configuration): one line, exit 2.
        print(f"qpgesture-models {args.command}: error: {e}", file=sys.stderr)
        return 2
    return int(rc or 0)


if __name__ == "__main__":
    sys.exit(main())
