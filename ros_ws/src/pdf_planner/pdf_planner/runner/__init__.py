"""The mission runner (scripts/run_mission.sh, `python -m pdf_planner.runner`): its command line,
the processes of a run and their supervision, the DDS domain it claims, its disk, and the
simulator's progress it follows."""
