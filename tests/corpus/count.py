"""Print how many bad-input cases each command has in the corpus, and where they come from.

    python tests/corpus/count.py

The scenario files (``*.toml`` here) run through ``run`` (every one) and, those with exit
2 (bad input found before anything runs), through ``check``, ``export-ssp`` and ``sweep``
(tests/test_reliability.py); ``commands.toml`` holds the command-line cases of every
command (tests/test_corpus_commands.py).
"""

from __future__ import annotations

import tomllib
from collections import Counter
from pathlib import Path

HERE = Path(__file__).resolve().parent


def counts() -> dict[str, Counter[str]]:
    """Return, per command, the number of cases by source (scenario files, commands.toml)."""
    table: dict[str, Counter[str]] = {}
    scenarios = sorted(HERE.glob("*.toml"))
    scenarios = [p for p in scenarios if p.name != "commands.toml"]
    input_errors = [p for p in scenarios if p.read_text().startswith("# expect-exit: 2")]
    for command, files in (("run", scenarios), ("check", input_errors),
                           ("export-ssp", input_errors), ("sweep", input_errors)):
        table.setdefault(command, Counter())["scenario files"] += len(files)
    for case in tomllib.loads((HERE / "commands.toml").read_text())["case"]:
        table.setdefault(case["args"][0], Counter())["commands.toml"] += 1
    return table


def main() -> None:
    """Print the table."""
    table = counts()
    print(f"{'command':<12}{'scenario files':>16}{'commands.toml':>15}{'total':>8}")
    for command in sorted(table, key=lambda c: -sum(table[c].values())):
        row = table[command]
        print(f"{command:<12}{row['scenario files']:>16}{row['commands.toml']:>15}"
              f"{sum(row.values()):>8}")
    print(f"{'all':<12}{sum(t['scenario files'] for t in table.values()):>16}"
          f"{sum(t['commands.toml'] for t in table.values()):>15}"
          f"{sum(sum(t.values()) for t in table.values()):>8}")


if __name__ == "__main__":
    main()
