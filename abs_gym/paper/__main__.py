"""``python -m abs_gym.paper``: :func:`abs_gym.paper.cli.main`."""

from abs_gym.paper.cli import main

if __name__ == "__main__":
    raise SystemExit(main())
