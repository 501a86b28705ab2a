"""The fuzz suite's counts, printed at the end of the pytest run (and so in the CI log)."""

from __future__ import annotations

TALLIES: dict = {}


def pytest_terminal_summary(terminalreporter) -> None:
    if not TALLIES:
        return
    from tests.fuzz.engine import Tally

    total = Tally()
    for t in TALLIES.values():
        total.cases += t.cases
        total.seconds += t.seconds
        total.slowest = max(total.slowest, t.slowest)
        for name, c in t.outcomes.items():
            total.outcomes.setdefault(name, type(c)()).update(c)
        total.bugs += t.bugs
    terminalreporter.section("fuzz: every reader loads or refuses in one line (issue 20)")
    terminalreporter.write_line(total.table())
