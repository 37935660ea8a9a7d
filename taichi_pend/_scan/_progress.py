"""Progress of a long scan in members (or of a threshold search in launches): a tqdm bar on a
terminal, plain log lines elsewhere."""

from __future__ import annotations

import sys
import time

__all__ = ["Progress", "command_line_mode", "make_progress"]


def _clock(seconds: float) -> str:
    seconds = int(max(0, seconds))
    return f"{seconds // 3600:d}:{seconds // 60 % 60:02d}:{seconds % 60:02d}"


class Progress:
    """Counts members done; kernels report member-steps, converted with ``n_steps``.

    mode: "bar" (tqdm: members, rate, ETA), "log" (a line every ``interval`` s on ``stream``:
    members done, percent, rate, ETA) or "off".  ``unit`` names what is counted (singular;
    default "member"; e.g. "launch" for a threshold search, which counts with :meth:`add`).
    """

    def __init__(self, total_members: int, n_steps: int, *, mode: str = "bar", done: int = 0,
                 desc: str = "scan", interval: float = 30.0, stream=None, unit: str = "member"):
        self.total, self.n_steps, self.mode, self.desc = total_members, n_steps, mode, desc
        self.unit = unit
        self.units = unit + ("es" if unit.endswith(("s", "sh", "ch", "x")) else "s")
        self.done = float(done)
        self.interval, self.stream = interval, stream or sys.stderr
        self.t0 = self.t_last = time.monotonic()
        self.building = False  # between compiling() and kernels_ready()
        self.restart = False  # the rate starts again at the next add() (see kernels_ready)
        self.rate_t0, self.rate_done = self.t0, self.done
        self.bar = None
        if mode == "bar":
            from tqdm.auto import tqdm

            self.bar = tqdm(total=total_members, initial=done, unit=" " + self.units, unit_scale=True,
                            desc=desc, leave=False, smoothing=0.1)
        elif mode == "log" and done:
            self._line(f"resuming with {done:,} of {total_members:,} {self.units} already done")

    def compiling(self, description: str) -> None:
        """The engine builds a kernel (``description``): its first launch compiles it, or loads it
        from Taichi's offline cache, where an earlier run left it."""
        if self.building:
            return
        self.building = True
        note = "compiling kernels (a first run compiles them; Taichi's offline cache serves later runs)"
        if self.bar is not None:
            self.bar.set_postfix_str("compiling kernels", refresh=True)
        elif self.mode == "log":
            self._line(f"{note}: {description}")

    def kernels_ready(self, seconds: float) -> None:
        """The launches that built kernels took ``seconds``: that segment (its compilation and
        its integration) is left out of the rate and the ETA, which count from its end on."""
        self.building = False
        self.restart = True  # at the next add(), with that segment's members
        if self.bar is not None:
            self.bar.set_postfix_str("", refresh=False)
        elif self.mode == "log":
            self._line(f"kernels ready in {seconds:.1f} s")

    def _line(self, text: str) -> None:
        print(f"[{self.desc}] {text}", file=self.stream, flush=True)

    def update(self, member_steps: float) -> None:
        """Kernel callback: ``member_steps`` more member-steps are done."""
        self.add(member_steps / self.n_steps)

    def add(self, members: float) -> None:
        self.done = min(self.total, self.done + members)
        if self.restart:
            # the segment that compiled: counted, but neither in the rate nor in tqdm's
            # smoothed rate (the bar's counter moves without a timed sample)
            self.restart = False
            self.rate_t0, self.rate_done = time.monotonic(), self.done
            if self.bar is not None:
                self.bar.n += members
                self.bar.last_print_n, self.bar.last_print_t = self.bar.n, self.bar._time()
                self.bar.refresh()
            return
        if self.bar is not None:
            self.bar.update(members)
        elif self.mode == "log":
            now = time.monotonic()
            if now - self.t_last >= self.interval:
                self.t_last = now
                self._line(self.status(now))

    def status(self, now=None) -> str:
        now = time.monotonic() if now is None else now
        rate = (self.done - self.rate_done) / max(now - self.rate_t0, 1e-9)
        eta = (self.total - self.done) / rate if rate > 0 else float("inf")
        eta_text = _clock(eta) if eta != float("inf") else "?"
        digits = 2 if self.unit != "member" and rate < 10 else 0  # a few launches a second
        return (f"{self.done:,.0f}/{self.total:,} {self.units} ({100 * self.done / max(self.total, 1):.1f}%), "
                f"{rate:,.{digits}f} {self.units}/s, elapsed {_clock(now - self.t0)}, ETA {eta_text}")

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        elif self.mode == "log":
            self._line(self.status())


def command_line_mode() -> str:
    """What the commands show: a bar on a terminal, log lines in a job's log file."""
    return "bar" if sys.stderr.isatty() else "log"


def make_progress(progress, total_members: int, n_steps: int, *, done: int = 0, unit: str = "member",
                  desc: str = "scan") -> Progress:
    """``progress``: True/"bar", "log", False/"off", or None (a bar on a terminal, else off);
    ``unit`` and ``desc`` as for :class:`Progress`."""
    if progress is None:
        mode = "bar" if sys.stderr.isatty() else "off"
    elif progress is True:
        mode = "bar"
    elif progress is False:
        mode = "off"
    elif progress in ("bar", "log", "off"):
        mode = progress
    else:
        raise ValueError(f"progress={progress!r}: use True, False, None, 'bar' or 'log'")
    return Progress(total_members, n_steps, mode=mode, done=done, unit=unit, desc=desc)
