"""`python -m pdf_planner.runner`: run a mission (scripts/run_mission.sh)."""
import sys

from pdf_planner.runner.cli import main

sys.exit(main())
