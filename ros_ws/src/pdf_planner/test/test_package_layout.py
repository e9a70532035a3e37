"""The rooms of the package: the core stays middleware-free, the package's tests need no ROS, every
node module is reachable through an entry point."""
from __future__ import annotations

import ast
import re
from pathlib import Path

PACKAGE_DIR = Path(__file__).resolve().parents[1]
CORE_DIR = PACKAGE_DIR / 'pdf_planner' / 'core'
NODES_DIR = PACKAGE_DIR / 'pdf_planner' / 'nodes'
TESTS_DIR = PACKAGE_DIR / 'test'
ROS_MODULES = {'rclpy', 'pdf_planner_msgs', 'builtin_interfaces', 'rosgraph_msgs', 'std_msgs',
               'rcl_interfaces', 'rosbags'}
"""What needs ROS 2 (or reads its bags): tests using them go in the repository's test/."""
ROS_ROOMS = ('pdf_planner.nodes', 'pdf_planner.msgs', 'pdf_planner.bag', 'pdf_planner.report',
             'pdf_planner.compare')


def imported_modules(path: Path) -> set[str]:
    """Top-level names of every module imported by the Python file at path."""
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding='utf-8'))):
        if isinstance(node, ast.Import):
            names.update(alias.name.split('.')[0] for alias in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module.split('.')[0])
    return names


LAYERS = ('scenario', 'geometry', 'ocean', 'density', 'vehicle', 'detection', 'planning',
          'evaluation', 'simulation')
"""The rooms of the core from the bottom up, as the paper builds on itself: the settings, the
geometry of W, the current (eq. 20), the goal PDF (eq. 9, whose components may drift with the
current), the vehicles (eqs. 1-3), track
detection (eqs. 5-12), the potential and planners (eqs. 13-22), what runs are scored with, and
the simulated mission that uses them all."""


def test_core_never_imports_rclpy():
    core_files = sorted(CORE_DIR.rglob('*.py'))
    assert len(core_files) > 30
    for path in core_files:
        assert not imported_modules(path) & {'rclpy', 'pdf_planner_msgs'}, path.name


def test_each_core_room_imports_only_the_rooms_below_it():
    rooms = sorted(path.name for path in CORE_DIR.iterdir()
                   if path.is_dir() and (path / '__init__.py').is_file())
    assert rooms == sorted(LAYERS), 'a room of core/ is missing from LAYERS, or LAYERS names one '\
                                    'that is gone'
    assert [path.name for path in CORE_DIR.glob('*.py')] == ['__init__.py'], \
        'every module of the core lives in a room'
    for path in CORE_DIR.glob('*/**/*.py'):
        room = path.relative_to(CORE_DIR).parts[0]
        allowed = {f'pdf_planner.core.{name}' for name in LAYERS[:LAYERS.index(room) + 1]}
        for module in first_party_modules(path):
            target = '.'.join(module.split('.')[:3])
            assert module.startswith('pdf_planner.core.') and target in allowed, (
                f'{path.relative_to(CORE_DIR)} imports {module}: {room} may import only '
                f'{sorted(allowed)}')


def first_party_modules(path: Path) -> set[str]:
    """The pdf_planner modules imported by the Python file at path."""
    tree = ast.parse(path.read_text(encoding='utf-8'))
    names = {alias.name for node in ast.walk(tree) if isinstance(node, ast.Import)
             for alias in node.names}
    names |= {node.module for node in ast.walk(tree)
              if isinstance(node, ast.ImportFrom) and node.module}
    return {name for name in names if name.startswith('pdf_planner')}


def test_the_package_tests_need_no_ros():
    """The rule of the two test rooms: ros_ws/src/pdf_planner/test holds the tests of what runs
    without ROS 2 (the core, the runner's and scenario's checks); test/ holds every test that
    needs it (message classes, rclpy, node processes, bags)."""
    test_files = sorted(TESTS_DIR.glob('*.py'))
    assert test_files
    for path in test_files:
        assert not imported_modules(path) & ROS_MODULES, path.name
        assert not any(module.startswith(ROS_ROOMS) for module in first_party_modules(path)), \
            path.name


def test_every_node_with_a_main_has_an_entry_point():
    setup_text = (PACKAGE_DIR / 'setup.py').read_text(encoding='utf-8')
    entry_modules = set(re.findall(r"pdf_planner\.nodes\.(\w+):main", setup_text))
    node_modules = {path.stem for path in NODES_DIR.glob('*.py')
                    if 'def main(' in path.read_text(encoding='utf-8')}
    assert node_modules == entry_modules
