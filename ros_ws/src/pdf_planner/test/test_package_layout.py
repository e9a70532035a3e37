"""The core stays middleware-free, and every node module is reachable through an entry point."""
from __future__ import annotations

import ast
import re
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parents[1]
CORE_DIR = PACKAGE_DIR / 'pdf_planner' / 'core'
NODES_DIR = PACKAGE_DIR / 'pdf_planner' / 'nodes'


def imported_modules(path: Path) -> set[str]:
    """Top-level names of every module imported by the Python file at path."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
        if isinstance(node, ast.Import):
            names.update(alias.name.split('.')[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split('.')[0])
    return names


def test_core_never_imports_rclpy():
    core_files = sorted(CORE_DIR.glob('*.py'))
    assert core_files
    for path in core_files:
        assert not imported_modules(path) & {'rclpy', 'pdf_planner_msgs'}, path.name


def test_every_node_with_a_main_has_an_entry_point():
    setup_text = (PACKAGE_DIR / 'setup.py').read_text(encoding='utf-8')
    entry_modules = set(re.findall(r"pdf_planner\.nodes\.(\w+):main", setup_text))
    node_modules = {path.stem for path in NODES_DIR.glob('*.py')
                    if 'def main(' in path.read_text(encoding='utf-8')}
    assert node_modules == entry_modules
