"""Start-up cost: ``import flexchain`` against ``import pinocchio, numpy``, and the first
``simulate()`` of a process against the second, each in fresh processes (medians).

    python benchmarks/bench_startup.py [--runs 7]

Prints the ratios the project holds itself to: ``import flexchain`` within 1.6x the import of
Pinocchio and NumPy, the first 0.2 s simulation of the paper link (N = 50) within 1.2x the
second. Both are measured inside each process with ``time.perf_counter`` around the statement,
so the interpreter's own start-up is not counted.
"""

from __future__ import annotations

import argparse
import json
import statistics
import subprocess
import sys

IMPORT = """
import time
t = time.perf_counter()
{statement}
print(time.perf_counter() - t)
"""

SIMULATE = """
import json, time
import flexchain as fc
link = fc.FlexibleLink(fc.Beam.rectangular(0.5, 0.08, 0.001, 200e9, 7850.0), segments=50)
model = fc.build(link)
times = []
for _ in range(2):
    t = time.perf_counter()
    model.simulate(0.2, progress=False)
    times.append(time.perf_counter() - t)
print(json.dumps(times))
"""


def _run(code: str) -> str:
    env = {"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1", "PATH": "/usr/bin:/bin"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True, env=env)
    return out.stdout.strip().splitlines()[-1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7, help="fresh processes per figure")
    runs = parser.parse_args().runs
    base = statistics.median(float(_run(IMPORT.format(statement="import pinocchio, numpy")))
                             for _ in range(runs))
    ours = statistics.median(float(_run(IMPORT.format(statement="import flexchain")))
                             for _ in range(runs))
    used = statistics.median(float(_run(IMPORT.format(
        statement="import flexchain; flexchain.FlexModel"))) for _ in range(runs))
    print(f"import pinocchio, numpy             {1e3 * base:8.1f} ms  (baseline)")
    print(f"import flexchain                    {1e3 * ours:8.1f} ms  {ours / base:5.2f} x")
    print(f"import flexchain; fc.FlexModel      {1e3 * used:8.1f} ms  {used / base:5.2f} x")
    pairs = [json.loads(_run(SIMULATE)) for _ in range(runs)]
    first = statistics.median(p[0] for p in pairs)
    second = statistics.median(p[1] for p in pairs)
    print(f"first simulate(0.2 s), N = 50       {1e3 * first:8.1f} ms  {first / second:5.2f} x "
          f"the second")
    print(f"second simulate(0.2 s), N = 50      {1e3 * second:8.1f} ms")


if __name__ == "__main__":
    main()
