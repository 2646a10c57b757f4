"""Put ``tests/`` on ``sys.path`` so benchmarks can use the numpy oracles.

The independent reference right-hand side (`oracles.reference`) is test code
and is not shipped in the package; the benchmarks use it as their baseline.
"""

import sys
from pathlib import Path

TESTS = Path(__file__).resolve().parents[1] / "tests"
if str(TESTS) not in sys.path:
    sys.path.insert(0, str(TESTS))
