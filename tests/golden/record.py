"""Record the golden runs anew: ``python -m tests.golden.record [NAME ...]`` (all runs without names)."""

from __future__ import annotations

import json
import sys

from tests.golden.runs import GOLDEN_FILE, GOLDEN_RUNS, compute, differences, load_golden


def main(argv: list[str]) -> int:
    names = set(argv)
    unknown = names - {r.name for r in GOLDEN_RUNS}
    if unknown:
        print(f"unknown golden runs: {', '.join(sorted(unknown))}", file=sys.stderr)
        return 2
    data = load_golden() if GOLDEN_FILE.exists() else {}
    for run in GOLDEN_RUNS:
        if names and run.name not in names:
            continue
        new = compute(run)
        if run.name in data:
            diff = differences(data[run.name], new)
            print(f"{run.name}: {'identical' if not diff else f'{len(diff)} differences'}")
            for line in diff[:20]:
                print(f"  {line}")
        else:
            print(f"{run.name}: new")
        data[run.name] = new
    data = {k: data[k] for k in sorted(data) if k in {r.name for r in GOLDEN_RUNS}}
    GOLDEN_FILE.write_text(json.dumps(data, indent=1, sort_keys=True) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
