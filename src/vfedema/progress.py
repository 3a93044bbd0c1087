"""What a long run tells whoever watches it: a callback ``progress(task, done, total)``.

The library calls it (or nothing, with ``progress=None``); the CLI turns the calls into
progress bars. ``task`` names what is running (e.g. ``"tissue time (h)"`` or ``"voicing
run 3 (412.5 Pa)"``), ``done`` and ``total`` are in that task's unit; a task is finished
when ``done >= total``.
"""

from __future__ import annotations

from collections.abc import Callable

Progress = Callable[[str, float, float], None]

TISSUE_TASK = "tissue time (h)"


def step_counter(progress: Progress | None, task: str, total: int) -> Callable[[int], None] | None:
    """A ``run_voicing``-style increment callback ``update(n)`` that reports the steps
    done so far as ``progress(task, steps, total)``; None without ``progress``."""
    if progress is None:
        return None
    done = 0

    def update(n: int) -> None:
        nonlocal done
        done += n
        progress(task, done, total)

    progress(task, 0, total)
    return update
