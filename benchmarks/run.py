"""Run every benchmark of the project in one process run, one after the other.

    python benchmarks/run.py

Each benchmark prints its own table; figures are ratios measured in this one run.
"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ORDER = ("sim_speed.py", "codegen_bench.py", "verify_bench.py", "sil_bench.py", "campaign_bench.py")


def main() -> int:
    status = 0
    for name in ORDER:
        script = HERE / name
        if not script.exists():
            print(f"== {name}: not present", flush=True)
            status = 1
            continue
        print(f"== {name}", flush=True)
        status |= subprocess.call([sys.executable, str(script)])
    return status


if __name__ == "__main__":
    raise SystemExit(main())
