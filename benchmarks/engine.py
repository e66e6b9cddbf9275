"""Run the engine benchmark without the CLI: ``python benchmarks/engine.py [--repeats N] [--quick]``.

Same as ``vmp-studio bench engine``; see benchmarks/README.md.
"""

from __future__ import annotations

import argparse

from app.bench.engine import run


def main() -> None:
    """Parse the options and run the benchmark."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=15, help="timed repetitions per case (median)")
    parser.add_argument("--quick", action="store_true", help="small sizes, for a smoke test")
    args = parser.parse_args()
    run(repeats=args.repeats, quick=args.quick)


if __name__ == "__main__":
    main()
