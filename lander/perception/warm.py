"""``python -m lander.perception.warm``: compile (or load) perception's kernels once, so that the
first flight or test on a machine does not spend ~15 s silently compiling (the Makefile runs it
after installing, and says so)."""

from __future__ import annotations

import time

from lander.config import MissionConfig
from lander.perception.frame import Perception


def main() -> None:
    started_s = time.perf_counter()
    Perception(MissionConfig())  # building one compiles every kernel it uses, cached on disk
    print(f"perception's kernels ready in {time.perf_counter() - started_s:.1f} s")


if __name__ == "__main__":
    main()
