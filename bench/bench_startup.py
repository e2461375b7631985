"""Start-up of the command line (issue 24 target: <= 0.5 s for --help and any bad-input reply).

Times whole processes (the ``taxisim`` entry as the console script runs it) and prints each against a
baseline measured in the same run: the same reply after importing every library module the commands use
(the start-up before the lazy imports, when building the parser imported all of them).

    python bench/bench_startup.py [--repeat N]
"""
from __future__ import annotations

import argparse
import os
import resource
import subprocess
import sys
import time

TARGET_S = 0.5
#: what building the parser imported before the imports became lazy
EAGER = ("import scipy.signal, scipy.stats, scipy.special, scipy.interpolate, scipy.optimize, scipy.integrate, "
         "scipy.linalg, mbs.simulate, mbs.studies.validation, mbs.studies.reproduce, mbs.studies.assess; ")
CASES = {
    "taxisim --help": ["--help"],
    "taxisim run --help": ["run", "--help"],
    "run --speed 2000 (bad input)": ["run", "--speed", "2000"],
    "mc --samples 1 (bad input)": ["mc", "--samples", "1"],
    "pem --pavement gravel (bad input)": ["pem", "--pavement", "gravel"],
}


def _wall(code: str, repeat: int) -> tuple:
    """(best wall time, best CPU time) [s] of ``repeat`` processes (CPU: user + system of the child, what a
    shared machine's load does not inflate)."""
    best, best_cpu = float("inf"), float("inf")
    for _ in range(repeat):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", code], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        best = min(best, time.perf_counter() - t0)
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        best_cpu = min(best_cpu, after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime)
    return best, best_cpu


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} cores; best of {args.repeat}")
    print(f"{'reply':<36}{'now [s]':>9}{'CPU [s]':>9}{'eager [s]':>11}{'CPU [s]':>9}{'ratio':>8}  target <= "
          f"{TARGET_S} s (wall; CPU beside it)")
    for name, argv in CASES.items():
        call = f"import sys; from mbs.cli import main; sys.exit(main({argv!r}))"
        now, now_cpu = _wall(call, args.repeat)
        eager, eager_cpu = _wall(EAGER + call, args.repeat)
        verdict = "met" if now <= TARGET_S else ("NOT met (CPU within)" if now_cpu <= TARGET_S else "NOT met")
        print(f"{name:<36}{now:9.3f}{now_cpu:9.3f}{eager:11.3f}{eager_cpu:9.3f}{now / eager:8.2f}  {verdict}")


if __name__ == "__main__":
    main()
