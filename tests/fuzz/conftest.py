"""The fuzz suite's counts, printed at the end of the pytest run (and so in the CI log).

Each fuzz test records its counts as a ``fuzz_counts`` user property; the reports carry them to
the controlling process (also under pytest-xdist), where they are summed and printed.
"""

from __future__ import annotations

import json
from collections import Counter

COUNTS: dict[str, dict] = {}


def pytest_runtest_logreport(report) -> None:
    if report.when != "call":
        return
    for key, value in getattr(report, "user_properties", ()):
        if key == "fuzz_counts":
            doc = json.loads(value)
            for target, counts in doc["per_target"].items():
                COUNTS[target] = {"counts": Counter(counts), "seconds": doc["seconds"],
                                  "slowest": doc["slowest_case_s"]}


def pytest_terminal_summary(terminalreporter) -> None:
    if not COUNTS:
        return
    from tests.fuzz.engine import Tally

    total = Tally()
    for target, rec in COUNTS.items():
        total.outcomes[target] = rec["counts"]
        total.cases += sum(rec["counts"].values())
        total.seconds += rec["seconds"]
        total.slowest = max(total.slowest, rec["slowest"])
    terminalreporter.section("fuzz: every reader loads or refuses in one line (issue 20)")
    terminalreporter.write_line(total.table())
