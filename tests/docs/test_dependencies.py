"""Every package declares what its code imports, so that on a stock Jazzy
``rosdep install --from-paths src --ignore-src`` plus requirements-jazzy.txt bring all of it.

Rosdep keys as ros/rosdistro's rosdep/python.yaml gives them; where it has none, the PyPI
package is pinned in requirements-jazzy.txt and named in the package.xml's comment.
"""
import ast
import pathlib
import re
import sys
import xml.etree.ElementTree as ElementTree

import pytest

ROOT = pathlib.Path(__file__).resolve().parents[2]
SRC = ROOT / 'src'
PACKAGES = sorted(p.parent.name for p in SRC.glob('*/package.xml'))

# ROS packages: the key is the package's name
ROS = {'rclpy', 'std_msgs', 'geometry_msgs', 'rosgraph_msgs', 'rcl_interfaces',
       'diagnostic_msgs', 'lifecycle_msgs', 'builtin_interfaces', 'launch', 'launch_ros',
       'ament_index_python'}
# module -> rosdep key (rosdep/python.yaml); the pip keys' versions come from
# requirements-jazzy.txt
KEYS = {'numpy': 'python3-numpy', 'yaml': 'python3-yaml', 'matplotlib': 'python3-matplotlib',
        'scipy': 'python3-scipy', 'tqdm': 'python3-tqdm', 'psutil': 'python3-psutil',
        'aiohttp': 'python3-aiohttp', 'rosbags': 'python3-rosbags-pip',
        'mcap_ros2': 'mcap-ros2-support'}
# module -> PyPI package, where rosdistro has no key
PYPI_ONLY = {'numba': 'numba', 'optuna': 'optuna', 'cmaes': 'cmaes', 'dask': 'dask',
             'distributed': 'distributed', 'mcap': 'mcap', 'foxglove': 'foxglove-sdk'}
APT = {key for key in KEYS.values() if not key.endswith('-pip') and key != 'mcap-ros2-support'}


def imported(package):
    """Top-level modules the package's code imports (setup.py aside: the build's)."""
    found = set()
    for path in (SRC / package).rglob('*.py'):
        if path.name == 'setup.py':
            continue
        for node in ast.walk(ast.parse(path.read_text(), str(path))):
            if isinstance(node, ast.Import):
                found |= {alias.name.split('.')[0] for alias in node.names}
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                found.add(node.module.split('.')[0])
    return found - set(sys.stdlib_module_names) - {package}


def declared(package):
    root = ElementTree.parse(SRC / package / 'package.xml').getroot()
    return {e.text for tag in ('depend', 'exec_depend') for e in root.iter(tag)}


def pinned(path):
    return dict(line.split('==') for line in path.read_text().split()
                if '==' in line and not line.startswith('#'))


@pytest.mark.parametrize('package', PACKAGES)
def test_each_import_is_a_declared_dependency(package):
    deps = declared(package)
    comment = (SRC / package / 'package.xml').read_text()
    jazzy = pinned(ROOT / 'requirements-jazzy.txt')
    for module in sorted(imported(package)):
        if module.startswith('nftsmc_') or module in ROS:
            assert module in deps, f'{package} imports {module}: not in its package.xml'
        elif module in KEYS:
            assert KEYS[module] in deps, f'{package} imports {module}: key {KEYS[module]}'
        elif module in PYPI_ONLY:
            name = PYPI_ONLY[module]
            assert name in jazzy, f'{package} imports {module}: not in requirements-jazzy.txt'
            assert re.search(rf'\b{name}\b', comment), f'{package}.xml does not name {name}'
        else:
            pytest.fail(f'{package} imports {module}: no rosdep key known here (add it)')


def test_requirements_jazzy_pins_as_requirements_and_the_dockerfile_installs_it():
    pins, jazzy = pinned(ROOT / 'requirements.txt'), pinned(ROOT / 'requirements-jazzy.txt')
    assert jazzy and all(pins[name] == version for name, version in jazzy.items())
    for name in PYPI_ONLY.values():
        assert name in jazzy
    dockerfile = (ROOT / 'docker' / 'Dockerfile').read_text()
    assert 'requirements-jazzy.txt' in dockerfile
    # the Ubuntu packages rosdep would install: the apt keys the package.xmls declare
    used = {key for package in PACKAGES for key in declared(package)} & APT
    apt = set(re.search(r'apt-get install[^&]*', dockerfile).group(0).split()) & APT
    assert apt == used


def test_the_readme_installs_what_rosdep_cannot():
    readme = (ROOT / 'README.md').read_text()
    section = readme[readme.index('## Sourced Jazzy install'):]
    assert 'rosdep install --from-paths src --ignore-src -y' in section
    assert 'pip install --user --break-system-packages -r requirements-jazzy.txt' in section


def test_the_check_sees_an_undeclared_import(tmp_path, monkeypatch):
    package = tmp_path / 'src' / 'demo'
    (package / 'demo').mkdir(parents=True)
    (package / 'demo' / 'node.py').write_text('import json\nimport scipy.signal\n'
                                              'from . import other\nfrom rclpy.node import Node\n')
    monkeypatch.setattr(sys.modules[__name__], 'SRC', tmp_path / 'src')
    assert imported('demo') == {'scipy', 'rclpy'}
