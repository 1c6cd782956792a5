"""Run the sksew command: ``python -m sksew``."""

from sksew.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
