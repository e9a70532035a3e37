"""Lint as a test: flake8 at ament's 99 columns over the package, the tests and the benchmarks."""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_flake8_is_clean():
    targets = [path for path in ('ros_ws/src/pdf_planner', 'test', 'benchmarks', 'conftest.py')
               if (ROOT / path).exists()]
    result = subprocess.run([sys.executable, '-m', 'flake8', *targets], cwd=ROOT,
                            capture_output=True, text=True, check=False)
    assert result.returncode == 0, result.stdout + result.stderr
