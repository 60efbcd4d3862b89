"""Terminal progress bar over simulated time (tqdm)."""

from __future__ import annotations

import sys
import time
from types import TracebackType
from typing import TextIO

from tqdm import tqdm


class Progress:
    """Progress of a run in simulated seconds, with real-time factor and ETA.

    ``update(sim_time)`` sets the absolute simulated time reached. The bar is disabled when
    ``quiet`` is set or ``file`` (default stderr) is not a TTY, and it appears only after
    ``min_duration_s`` of wall time, so short runs print nothing. RTF = sim time / wall time
    since construction.
    """

    def __init__(
        self,
        duration_s: float,
        *,
        quiet: bool = False,
        min_duration_s: float = 2.0,
        file: TextIO | None = None,
        desc: str = "sim",
    ) -> None:
        out = sys.stderr if file is None else file
        isatty = getattr(out, "isatty", None)
        self.disabled = bool(quiet or not (callable(isatty) and isatty()))
        self.duration_s = float(duration_s)
        self._t0 = time.perf_counter()
        self._bar = tqdm(
            total=self.duration_s,
            desc=desc,
            unit="s",
            file=out,
            disable=self.disabled,
            delay=min_duration_s,
            dynamic_ncols=True,
            bar_format="{desc}: {percentage:3.0f}%|{bar}| {n:.3f}/{total:.3f} s "
            "[{elapsed}<{remaining}{postfix}]",
        )

    def update(self, sim_time: float) -> None:
        """Advance the bar to the simulated time ``sim_time`` (s)."""
        if self.disabled:
            return
        bar = self._bar
        wall = time.perf_counter() - self._t0
        if wall > 0.0:
            bar.set_postfix_str(f"RTF {sim_time / wall:.2f}x", refresh=False)
        bar.update(min(float(sim_time), self.duration_s) - bar.n)

    def close(self) -> None:
        """Close the bar (leaves the final line on the terminal)."""
        self._bar.close()

    def __enter__(self) -> Progress:
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        self.close()
