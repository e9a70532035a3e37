"""`python -m pdf_planner.core.scenario > docs/scenario.md`: the reference of every scenario
field, generated from the settings tree."""
from pdf_planner.core.scenario.settings import reference_markdown

print(reference_markdown(), end='')
