"""`qpgesture-models`: one entry point, one subcommand per task.

Adding a subcommand: write a module with

    def register(sub):                      # sub: argparse subparsers action
        p = sub.add_parser("fit-mel-pq", help="...")
        p.add_argument(...)
        p.set_defaults(func=run)            # run(args) -> int | None (exit status)

and add its module name and command names to `COMMAND_MODULES` below. Modules are imported lazily only when
their command runs, except for `register` itself, so keep heavy imports (torch, onnx) inside
`run`, not at module top level, for a fast `--help`.
"""

from __future__ import annotations

import argparse
import importlib
import sys

# module (inside qpgesture_models) -> the commands its register(sub) defines (listed here too, so
# that a command whose module needs a package this environment lacks, such as torch in the
# serving environment of requirements-serve.lock, still shows and says what to install).
# Order is the --help order.
COMMAND_MODULES = [
    ("train_vqvae", ["train-vqvae"]),
    ("train_phase", ["train-phase"]),
    ("export", ["export-vqvae", "export-phase"]),
    ("plot_phase", ["plot-phase"]),
    ("train_motion_ae", ["train-motion-ae", "export-motion-encoder"]),  # FGD features
    ("plot_eval", ["plot-speed-hist", "plot-phase-pca", "plot-codes"]),
    # audio quantizers and text encoder:
    ("audio_melpq", ["fit-mel-pq"]),
    ("audio_oww", ["fit-oww-kmeans"]),
    ("vq_wav2vec", ["export-vq-wav2vec"]),
    ("text_encoder", ["export-text-encoder", "text-reference"]),
]

INSTALL_HINT = "bash scripts/setup.sh --train installs the training environment"


def _unavailable(command: str, missing: str):
    def run(_args) -> int:
        print(f"qpgesture-models {command}: needs the Python package {missing!r}, which this "
              f"environment lacks ({INSTALL_HINT})", file=sys.stderr)
        return 2

    return run


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="qpgesture-models",
        description="Train and export the QPGesture networks to ONNX with model cards.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True
    for mod, commands in COMMAND_MODULES:
        try:
            module = importlib.import_module(f"qpgesture_models.{mod}")
        except ModuleNotFoundError as e:
            if e.name is None or e.name.startswith("qpgesture_models"):
                raise
            for command in commands:
                p = sub.add_parser(command, help=f"(unavailable here: needs {e.name})")
                p.set_defaults(func=_unavailable(command, e.name), unavailable=True)
            continue
        module.register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra and not getattr(args, "unavailable", False):
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    try:
        rc = args.func(args)
    except (OSError, ValueError) as e:
        # Bad input (a missing or malformed file, an unknown configuration): one line, exit 2.
        print(f"qpgesture-models {args.command}: error: {e}", file=sys.stderr)
        return 2
    return int(rc or 0)


if __name__ == "__main__":
    sys.exit(main())
